# The freezer store, its product list a SQLite database (table products: tag, class, weight_kg)
# made by the sqlite3 command (make_products.sh).
name: freezer
knowledge:
  ontology: [../../../../ontology, ice_cream.dl]
  rules: [../../../../rules]
world: world.yaml
products: products.db
