#!/bin/sh
# Makes products.db, this store's product list, with the sqlite3 command.
set -e
cd "$(dirname "$0")"
rm -f products.db
sqlite3 products.db "CREATE TABLE products(tag TEXT, class TEXT, weight_kg REAL);
INSERT INTO products VALUES ('ice_1', 'ice_cream', 0.9), ('ice_2', 'ice_cream', 0.5),
  ('peas_1', 'frozen_peas', 0.74), ('yog_1', 'yoghurt', 1.0);"
