# A UTF-16 product list gets a located error, not a crash.
name: store_products_utf16
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: ../../../../rules/default_store/world.yaml
products: products.tsv
