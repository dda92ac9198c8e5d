# Odometry that drifts: 2% long on distance, 1% on turns, its heading turning 0.6 degrees left per
# metre and a random walk of 3 mm and 0.1 degrees per square-root metre. With localization the
# robot corrects its belief at every table by the table's landmarks; `localization: false` (see
# drift_no_localization.yaml) shows what the drift alone does to the placements.
odometry:
  scale_error: 0.02
  turn_scale_error: 0.01
  heading_drift_rad_per_m: 0.01
  noise_m_per_sqrt_m: 0.003
  noise_rad_per_sqrt_m: 0.002
seed: 3
localization: false
