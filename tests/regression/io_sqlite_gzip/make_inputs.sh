#!/bin/sh
# Makes this case's inputs: a SQLite database with the sqlite3 command, a gzip fact file.
set -e
cd "$(dirname "$0")/facts"
rm -f store.db
sqlite3 store.db "CREATE TABLE product(tag TEXT, weight REAL, shelf INTEGER);
INSERT INTO product VALUES ('cube_8', 0.5, 3), ('hagelslag', 0.25, 1), ('pindakaas', 1.5, 3);
CREATE VIEW heavy AS SELECT tag FROM product WHERE weight > 1;"
printf '1\t2\n2\t3\n' | gzip -n > edge.facts.gz
