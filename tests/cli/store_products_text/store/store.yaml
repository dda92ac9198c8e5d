# Rows with a trailing tab, an empty field, invalid UTF-8, a NUL byte, weights that are not floats by the reasoner's rule (nan, inf, 1e400, 0.5 kg).
name: store_products_text
knowledge:
  ontology: [../../../../ontology]
  rules: [../../../../rules]
world: ../../../../rules/default_store/world.yaml
products: products.tsv
