# room: an 8 x 6 m office after the thesis's room experiments (ch. 6): tiled floor, ceiling tiles
# with four light panels, two doors, posters and a notice board, a table and a cabinet, one
# plain wall, and a person walking along the far wall. The teach path "loop" is about 10 m.
name: room
seed: 3
wall_height: 2.6
ambient: 0.5
materials:
  wall: {type: plain, color: [214, 208, 196], variation: 6}
  blue_wall: {type: plain, color: [150, 170, 190], variation: 5}
  floor: {type: tiles, size: 0.4, color: [168, 160, 148], color2: [95, 90, 85], line_width: 0.012, variation: 14}
  ceiling: {type: tiles, size: 0.6, color: [232, 232, 226], color2: [160, 160, 158], line_width: 0.015, variation: 4}
  door: {type: door, color: [140, 95, 60], color2: [80, 75, 70], variation: 10}
  poster_a: {type: poster, color: [235, 230, 220], color2: [30, 30, 60], seed: 1}
  poster_b: {type: poster, color: [250, 240, 200], color2: [120, 20, 20], seed: 2}
  poster_c: {type: poster, color: [220, 235, 240], color2: [20, 60, 30], seed: 3}
  notice: {type: text, color: [196, 160, 110], color2: [40, 40, 45]}
  whiteboard: {type: text, color: [245, 245, 245], color2: [60, 60, 160], seed: 5}
  blinds: {type: stripes, size: 0.05, line_width: 0.01, color: [235, 235, 240], color2: [150, 150, 160], vertical: false}
  wood: {type: noise, size: 0.08, color: [150, 110, 70], variation: 22}
  metal: {type: stripes, size: 0.4, line_width: 0.01, color: [120, 125, 130], color2: [70, 70, 75]}
  shirt: {type: stripes, size: 0.2, line_width: 0.09, color: [60, 80, 130], color2: [200, 200, 190], vertical: false}
areas:
  - {min: [0, 0], max: [8, 6], floor: floor, ceiling: ceiling}
walls:
  # Counter-clockwise, so the room is on the left of each wall: room.0 south, room.1 east,
  # room.2 north, room.3 west.
  - {name: room, polyline: [[0, 0], [8, 0], [8, 6], [0, 6]], closed: true, material: wall, skirting: 0.1}
doors:
  - {wall: room.0, at: 2.2, width: 0.9, material: door}
  - {wall: room.2, at: 1.6, width: 0.9, material: door}  # room.2 runs from x = 8 to x = 0
decals:
  - {wall: room.0, at: 4.6, bottom: 1.1, width: 0.7, height: 0.9, material: poster_a}
  - {wall: room.0, at: 6.4, bottom: 0.9, width: 1.6, height: 1.1, material: whiteboard}
  - {wall: room.1, at: 1.5, bottom: 1.0, width: 1.2, height: 0.9, material: notice}
  - {wall: room.1, at: 4.2, bottom: 0.9, width: 1.4, height: 1.3, material: blinds}
  - {wall: room.2, at: 4.0, bottom: 1.2, width: 0.6, height: 0.8, material: poster_b}
  - {wall: room.3, at: 1.4, bottom: 1.1, width: 0.8, height: 1.0, material: poster_c}
  # room.2 between x = 8 and x = 5.5 and room.3 beyond y = 4 stay plain.
boxes:
  - {center: [3.6, 2.9], size: [1.4, 0.8, 0.75], material: wood}      # table in the middle of the loop
  - {center: [0.3, 3.6], size: [0.5, 1.2, 1.9], material: metal}      # cabinet against the west wall
  - {center: [7.6, 5.6], size: [0.6, 0.6, 1.1], material: blue_wall}  # a pillar-like box in a corner
lights:
  - {name: lamp1, at: [2, 1.5]}
  - {name: lamp2, at: [6, 1.5]}
  - {name: lamp3, at: [2, 4.5]}
  - {name: lamp4, at: [6, 4.5]}
people:
  - {from: [1.2, 5.4], to: [6.2, 5.4], speed: 0.6, material: shirt}
paths:
  - name: loop
    waypoints: [[1.5, 1.2], [5.0, 1.2], [6.2, 2.2], [6.2, 3.6], [5.0, 4.4], [2.8, 4.4]]
