# corridor: an L-shaped corridor 2 m wide, 20 m along x then 10 m along y after a left turn, after
# the thesis's corridor experiments (ch. 5-7): long plain stretches with few features, doors at
# intervals, ceiling lights every 3 m, a notice board and a few posters, a person walking near
# the far wall of the second leg. The teach path "L" is about 29 m.
name: corridor
seed: 11
wall_height: 2.7
ambient: 0.5
materials:
  wall: {type: plain, color: [200, 196, 182], variation: 5}
  floor: {type: noise, size: 0.3, color: [120, 118, 112], variation: 10}
  ceiling: {type: tiles, size: 0.6, color: [228, 228, 222], color2: [165, 165, 160], line_width: 0.015, variation: 3}
  door: {type: door, color: [110, 80, 55], color2: [70, 70, 70], variation: 8}
  grey_door: {type: door, color: [150, 155, 160], color2: [60, 60, 62], variation: 4}
  poster_a: {type: poster, color: [240, 235, 225], color2: [20, 30, 90], seed: 11}
  poster_b: {type: poster, color: [230, 240, 230], color2: [90, 20, 20], seed: 12}
  notice: {type: text, color: [190, 150, 100], color2: [35, 35, 40]}
  shirt: {type: stripes, size: 0.15, line_width: 0.07, color: [140, 40, 40], color2: [40, 40, 40], vertical: false}
areas:
  - {min: [-1, -1], max: [21, 1], floor: floor, ceiling: ceiling}
  - {min: [19, 1], max: [21, 10], floor: floor, ceiling: ceiling}
walls:
  # Counter-clockwise around the corridor: c.0 south (x -1..21), c.1 east (y -1..10), c.2 the far
  # end, c.3 inner corner wall (x = 19, y 10..1), c.4 north (x 19..-1), c.5 the near end.
  - {name: c, polyline: [[-1, -1], [21, -1], [21, 10], [19, 10], [19, 1], [-1, 1]], closed: true, skirting: 0.08}
doors:
  - {wall: c.0, at: 4.0, material: door}
  - {wall: c.0, at: 11.5, material: grey_door}
  - {wall: c.0, at: 17.0, material: door}
  - {wall: c.4, at: 7.0, material: door}
  - {wall: c.4, at: 14.5, material: door}
  - {wall: c.1, at: 1.8, material: door}
  - {wall: c.1, at: 5.0, material: grey_door}
  - {wall: c.3, at: 3.0, material: door}
decals:
  - {wall: c.4, at: 10.5, bottom: 1.1, width: 0.6, height: 0.85, material: poster_a}
  - {wall: c.0, at: 8.0, bottom: 1.0, width: 1.2, height: 0.9, material: notice}
  - {wall: c.1, at: 8.5, bottom: 1.2, width: 0.6, height: 0.8, material: poster_b}
  - {wall: c.2, at: 1.0, bottom: 1.0, width: 0.7, height: 1.0, material: poster_a}
  # The end of the first leg, which the robot faces while it turns: a notice board and a poster
  # low enough to be in the camera's view (0.45 m high, 25 degrees up) from 1.5 m, where the turn
  # begins. (Higher up, the camera saw a blank wall for the first 1.5 m of the turn and every
  # family drove on into the end wall.)
  - {wall: c.1, at: 0.6, bottom: 0.45, width: 1.0, height: 0.6, material: notice}
  - {wall: c.0, at: 20.3, bottom: 0.5, width: 0.5, height: 0.7, material: poster_b}
lights:
  - {name: lamp1, at: [1, 0]}
  - {name: lamp2, at: [4, 0]}
  - {name: lamp3, at: [7, 0]}
  - {name: lamp4, at: [10, 0]}
  - {name: lamp5, at: [13, 0]}
  - {name: lamp6, at: [16, 0]}
  - {name: lamp7, at: [19, 0]}
  - {name: lamp8, at: [20, 3], size: [0.3, 1.2]}
  - {name: lamp9, at: [20, 6], size: [0.3, 1.2]}
  - {name: lamp10, at: [20, 9], size: [0.3, 1.2]}
people:
  - {from: [20.65, 2.5], to: [20.65, 9.3], speed: 0.5, material: shirt}
paths:
  - name: L
    waypoints: [[0, 0], [20, 0], [20, 9]]
