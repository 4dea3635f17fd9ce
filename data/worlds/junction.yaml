# junction: a T junction for the graph issue: a main corridor 20 m along x (2 m wide) and a
# branch 9 m long going south from its middle. Four teach paths share stretches of the main
# corridor and the branch, so that their key images can be joined into one graph.
name: junction
seed: 31
wall_height: 2.7
ambient: 0.5
materials:
  wall: {type: plain, color: [205, 200, 186], variation: 5}
  branch_wall: {type: plain, color: [185, 200, 190], variation: 5}
  floor: {type: tiles, size: 0.5, color: [140, 135, 128], color2: [85, 82, 80], line_width: 0.01, variation: 10}
  ceiling: {type: tiles, size: 0.6, color: [230, 230, 224], color2: [162, 162, 160], line_width: 0.015, variation: 3}
  door: {type: door, color: [115, 82, 55], color2: [70, 70, 70], variation: 8}
  poster_a: {type: poster, color: [240, 236, 226], color2: [25, 35, 90], seed: 31}
  poster_b: {type: poster, color: [232, 240, 228], color2: [95, 25, 25], seed: 32}
  poster_c: {type: poster, color: [245, 240, 215], color2: [30, 80, 30], seed: 33}
  notice: {type: text, color: [192, 152, 102], color2: [35, 35, 40]}
  stripes: {type: stripes, size: 0.3, line_width: 0.05, color: [205, 200, 186], color2: [90, 110, 150]}
areas:
  - {min: [0, -1], max: [20, 1], floor: floor, ceiling: ceiling}
  - {min: [9, -10], max: [11, -1], floor: floor, ceiling: ceiling}
walls:
  # Counter-clockwise: t.0 main south-west (x 0..9), t.1 branch west (y -1..-10), t.2 branch end,
  # t.3 branch east (y -10..-1), t.4 main south-east (x 11..20), t.5 east end, t.6 main north
  # (x 20..0), t.7 west end.
  - {name: t, polyline: [[0, -1], [9, -1], [9, -10], [11, -10], [11, -1], [20, -1], [20, 1], [0, 1]], closed: true, skirting: 0.08}
doors:
  - {wall: t.0, at: 4.0, material: door}
  - {wall: t.6, at: 5.0, material: door}
  - {wall: t.6, at: 14.0, material: door}
  - {wall: t.1, at: 5.0, material: door}
  - {wall: t.4, at: 5.5, material: door}
decals:
  - {wall: t.6, at: 10.0, bottom: 1.0, width: 1.4, height: 0.9, material: notice}  # faces the branch
  - {wall: t.6, at: 2.0, bottom: 1.1, width: 0.6, height: 0.8, material: poster_a}
  - {wall: t.6, at: 17.5, bottom: 1.1, width: 0.6, height: 0.8, material: poster_b}
  - {wall: t.3, at: 3.0, bottom: 1.1, width: 0.6, height: 0.8, material: poster_c}
  - {wall: t.2, at: 1.0, bottom: 0.0, width: 2.0, height: 2.7, material: stripes}
  - {wall: t.5, at: 1.0, bottom: 1.0, width: 0.8, height: 1.0, material: poster_c}
  - {wall: t.7, at: 1.0, bottom: 1.0, width: 0.8, height: 1.0, material: poster_b}
lights:
  - {name: lamp1, at: [2, 0]}
  - {name: lamp2, at: [6, 0]}
  - {name: lamp3, at: [10, 0]}
  - {name: lamp4, at: [14, 0]}
  - {name: lamp5, at: [18, 0]}
  - {name: lamp6, at: [10, -4], size: [0.3, 1.2]}
  - {name: lamp7, at: [10, -8], size: [0.3, 1.2]}
paths:
  - {name: west_east, waypoints: [[1, 0], [10, 0], [19, 0]]}
  - {name: west_south, waypoints: [[1, 0], [10, 0], [10, -9]]}
  - {name: south_east, waypoints: [[10, -9], [10, 0], [19, 0]]}
  - {name: east_west, waypoints: [[19, 0], [10, 0], [1, 0]]}
