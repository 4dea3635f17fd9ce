# room_corridor: from a 6 x 5 m room through an open door into a corridor 2 m wide with two
# right-angle turns (left, then right), after the thesis's room-to-corridor runs. The teach path
# "through" is about 25 m.
name: room_corridor
seed: 21
wall_height: 2.6
ambient: 0.5
materials:
  wall: {type: plain, color: [210, 205, 192], variation: 6}
  corridor_wall: {type: plain, color: [190, 196, 200], variation: 4}
  floor: {type: tiles, size: 0.3, color: [160, 150, 135], color2: [90, 85, 80], line_width: 0.01, variation: 12}
  corridor_floor: {type: noise, size: 0.25, color: [115, 112, 108], variation: 9}
  ceiling: {type: tiles, size: 0.6, color: [232, 232, 226], color2: [160, 160, 158], line_width: 0.015, variation: 4}
  door: {type: door, color: [125, 85, 55], color2: [75, 72, 70], variation: 10}
  poster_a: {type: poster, color: [238, 232, 220], color2: [30, 30, 70], seed: 21}
  poster_b: {type: poster, color: [225, 240, 235], color2: [20, 70, 40], seed: 22}
  notice: {type: text, color: [200, 165, 115], color2: [40, 40, 45]}
  whiteboard: {type: text, color: [245, 245, 245], color2: [150, 40, 40], seed: 9}
  wood: {type: noise, size: 0.08, color: [145, 105, 70], variation: 20}
  radiator: {type: stripes, size: 0.06, line_width: 0.02, color: [225, 225, 225], color2: [150, 150, 150]}
areas:
  - {min: [0, 0], max: [6, 5], floor: floor, ceiling: ceiling}
  - {min: [6, 1.5], max: [14, 3.5], floor: corridor_floor, ceiling: ceiling}
  - {min: [12, 3.5], max: [14, 10.5], floor: corridor_floor, ceiling: ceiling}
  - {min: [14, 8.5], max: [20, 10.5], floor: corridor_floor, ceiling: ceiling}
walls:
  # The room, counter-clockwise: room.0 south, room.1 east (with the door), room.2 north, room.3 west.
  - {name: room, polyline: [[0, 0], [6, 0], [6, 5], [0, 5]], closed: true, skirting: 0.1}
  # The corridor, with its inside on the left: hall.0 ... hall.6.
  - name: hall
    polyline: [[6, 1.5], [14, 1.5], [14, 8.5], [20, 8.5], [20, 10.5], [12, 10.5], [12, 3.5], [6, 3.5]]
    material: corridor_wall
    skirting: 0.08
doors:
  - {wall: room.1, at: 2.5, width: 1.0, open: true}
  - {wall: room.2, at: 4.5, material: door}
  - {wall: hall.0, at: 4.0, material: door}
  - {wall: hall.1, at: 3.5, material: door}
  - {wall: hall.5, at: 3.0, material: door}
  - {wall: hall.2, at: 3.0, material: door}
  # Along the first leg's last 3 m (its north wall) and in the second turn (the north wall of the
  # last leg): the camera saw only plain walls there.
  - {wall: hall.6, at: 1.2, material: door}
  - {wall: hall.4, at: 5.5, material: door}
decals:
  - {wall: room.0, at: 3.0, bottom: 0.9, width: 1.6, height: 1.1, material: whiteboard}
  - {wall: room.3, at: 2.5, bottom: 1.1, width: 0.7, height: 0.9, material: poster_a}
  - {wall: room.2, at: 2.0, bottom: 1.1, width: 0.9, height: 0.7, material: notice}
  - {wall: room.0, at: 5.2, bottom: 0.2, width: 0.9, height: 0.6, material: radiator}
  - {wall: hall.6, at: 3.0, bottom: 1.1, width: 0.6, height: 0.8, material: poster_b}
  - {wall: hall.4, at: 3.0, bottom: 1.0, width: 1.0, height: 0.8, material: notice}
  - {wall: hall.3, at: 1.0, bottom: 1.0, width: 0.7, height: 1.0, material: poster_a}
  # The ends of the first and second legs, which the robot faces from far off and while it turns:
  # low enough to be in the camera's view (0.45 m high) up to the turn. Without them the camera saw
  # a blank wall ahead for the last 3 m of each leg and every family was lost there.
  - {wall: hall.1, at: 1.0, bottom: 0.45, width: 1.0, height: 0.6, material: notice}
  - {wall: hall.4, at: 7.0, bottom: 0.5, width: 0.8, height: 0.7, material: poster_b}
  - {wall: hall.0, at: 6.4, bottom: 0.2, width: 0.9, height: 0.6, material: radiator}
boxes:
  - {center: [2.5, 3.8], size: [1.6, 0.8, 0.75], material: wood}
  - {center: [5.5, 4.5], size: [0.6, 0.6, 1.4], material: corridor_wall}
lights:
  - {name: room1, at: [1.5, 1.5]}
  - {name: room2, at: [4.5, 1.5]}
  - {name: room3, at: [1.5, 3.8]}
  - {name: room4, at: [4.5, 3.8]}
  - {name: hall1, at: [8, 2.5]}
  - {name: hall2, at: [11, 2.5]}
  - {name: hall3, at: [13, 5], size: [0.3, 1.2]}
  - {name: hall4, at: [13, 8], size: [0.3, 1.2]}
  - {name: hall5, at: [16, 9.5]}
  - {name: hall6, at: [19, 9.5]}
paths:
  - name: through
    waypoints: [[1.0, 1.0], [3.0, 2.5], [13, 2.5], [13, 9.5], [18.5, 9.5]]
