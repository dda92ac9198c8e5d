# A UTF-8 byte order mark before the header is not part of it; a CR LF file reads the same.
name: store_products_bom
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: ../../../../rules/default_store/world.yaml
products: products.tsv
