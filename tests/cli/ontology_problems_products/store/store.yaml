# Products of classes with ontology problems (or inheriting from one) need inspection: not placed.
name: ontology-problems-products
knowledge:
  ontology: [../../../../ontology, broken.dl]
  rules: [../../../../rules]
world: ../../../../rules/default_store/world.yaml
products: products.tsv
