# A waypoint or a key given twice in world.yaml is rejected with its line.
name: store_world_duplicates
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: world.yaml
products: products.tsv
