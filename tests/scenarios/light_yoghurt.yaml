# A yoghurt listed as full (1.0 kg) that lost contents on the way: the wrist weighs 0.6 kg.
true_mass_kg:
  april_tag_cube_15: 0.6
