# A product list with CR-only line ends (old Mac files) is read line by line.
name: store_products_cr
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: ../../../../rules/default_store/world.yaml
products: products.tsv
