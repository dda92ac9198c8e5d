# The report's world: a stock table where deliveries arrive, a refrigerated table, a bin and a
# shelf, each with the waypoint the robot stands at to reach it. Positions in metres and radians,
# in the store's frame (x forward, y left, z up). The simulator reads this file too.
waypoints:
  wp0:        {x: 0.0, y: 0.0, yaw: 0.0}
  wp_table_1: {x: 1.5, y: 1.0, yaw: 0.0}
  wp_table_2: {x: 1.5, y: -1.0, yaw: 0.0}
  wp_table_3: {x: -1.5, y: -1.0, yaw: 3.14159}
  wp_table_4: {x: -1.5, y: 1.0, yaw: 3.14159}
  wp_table_5: {x: 0.0, y: 2.0, yaw: 1.5708}
tables:
  - {name: stock_table,        kind: stock,        waypoint: wp_table_1, label: Stock table}
  - {name: refrigerator_table, kind: refrigerated, waypoint: wp_table_2, label: Refrigerator table}
  - {name: bin_table,          kind: bin,          waypoint: wp_table_3, label: Bin table}
  - {name: shelf_table,        kind: shelf,        waypoint: wp_table_4, label: Shelf table}
  - {name: freezer_table,      kind: freezer,      waypoint: wp_table_5, label: Freezer}
delivery_table: stock_table
robots:
  - {name: robot1, start: wp0}
