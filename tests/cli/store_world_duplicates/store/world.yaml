waypoints:
  wp0: {x: 0.0, y: 0.0}
  wp_table_1: {x: 1.0, y: 0.0}
  wp0: {x: 5.0, y: 5.0}
tables:
  - {name: stock_table, kind: stock, waypoint: wp_table_1, depth: 0.4, depth: 0.5}
robots:
  - {name: robot1, start: wp0}
tags:
  cube_1: 1
  cube_1: 2
  [a, b]: 3
