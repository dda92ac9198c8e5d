# 'products' naming a folder is an error, not an empty product list.
name: store_products_folder
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: ../../../../rules/default_store/world.yaml
products: .
