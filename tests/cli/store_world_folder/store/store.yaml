# 'world' naming a folder is an error with the manifest's path.
name: store_world_folder
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: .
products: products.tsv
