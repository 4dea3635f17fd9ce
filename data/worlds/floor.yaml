# floor: one office floor for automatic junction finding between teach runs ("mapctl link --auto")
# with a forward-facing camera. Three separate parts (walls between, no openings), all corridors
# 2 m wide; the waypoints below are on the corridor centre lines.
#
# 1. The loop (x -1..7, y -1..5): a rectangular corridor circuit around a 4 x 2 m block
#    (x 1..5, y 1..3). Centre lines: south leg y = 0 (x 0..6), east leg x = 6 (y 0..4), north leg
#    y = 4 (x 6..0), west leg x = 0 (y 4..0). Its east side is one straight corridor x 5..7 from
#    y = -8 to y = 11: the side corridor S (y -8..-1) leaves the south-east corner southwards, the
#    side corridor N (y 5..11) leaves the north-east corner northwards.
# 2. The crossing (centre (20, 2)): two corridors crossing like a plus sign, arms 7 m long
#    (x 13..27 along y = 2, y -5..9 along x = 20). Not connected to the loop.
# 3. The twin (x -1..13, y -15..-13): a straight corridor along y = -14 with the loop's materials
#    (wall, floor tiles, ceiling, doors) and its lamp spacing (3 m along the south leg), but its own
#    posters and notices and other door positions. Not connected to anything.
#
# Teach paths (88 m in all):
#   loop      24.0 m  counter-clockwise once round the loop from (1, 0) facing +x, then on along the
#                     south leg to (5, 0): the same run sees the south leg x 1..5 facing +x twice
#                     (loop closure within one run).
#   diverge   16.0 m  from (0, 3.5) down the west leg (-y), left into the south leg (+x), right at
#                     the south-east corner into side corridor S (-y) to (6, -6.5). Shares with loop,
#                     same direction: the west leg x = 0, y 3.5..0 (-y) and the south leg y = 0,
#                     x 0..6 (+x), about 9 m (loop's second pass; the south leg also with loop's
#                     first pass); they part at the south-east corner (6, 0), where loop turns left
#                     (north) and diverge turns right (south).
#   merge     11.2 m  from (6, 10) in side corridor N down to the north-east corner (-y), right into
#                     the north leg (-x) to (0.8, 4). Shares with loop, same direction: the north leg
#                     y = 4, x 6..0.8 (-x), about 5 m; they meet at the north-east corner (6, 4),
#                     where loop turns left (from +y) and merge turns right (from -y).
#   cross_we  12.4 m  straight through the crossing, (13.8, 2) -> (26.2, 2), +x.
#   cross_sn  12.4 m  straight through the crossing, (20, -4.2) -> (20, 8.2), +y. cross_we and
#                     cross_sn share the position (20, 2) but never a view direction (90 degrees
#                     apart): not a junction.
#   twin      12.0 m  along the twin, (0, -14) -> (12, -14), +x: like the loop's south leg (+x) but a
#                     different place; must not be linked to it.
# No other pair shares a same-direction stretch: diverge and merge both pass x = 6 in the loop's
# east side, but only in the side corridors (diverge y 0..-6.5, merge y 10..4, both -y) and merge
# ends at (0.8, 4) facing -x, before the west leg where diverge starts (facing -y). merge faces -y
# down the east leg, which loop drives +y (opposite directions).
#
# Every wall is decorated every 2-3 m (doors, posters, notices, boards, radiators; every decal has
# its own material, so no two look alike except the doors), and the walls the robot faces at the
# end of a leg carry a low poster or notice, in the camera's view (0.45 m high) up to the turn.
name: floor
seed: 41
wall_height: 2.7
ambient: 0.5
materials:
  wall: {type: plain, color: [205, 200, 188], variation: 5}
  cross_wall: {type: plain, color: [196, 204, 210], variation: 5}
  floor: {type: tiles, size: 0.5, color: [142, 136, 128], color2: [86, 82, 80], line_width: 0.012, variation: 12}
  cross_floor: {type: tiles, size: 0.4, color: [150, 128, 104], color2: [80, 70, 62], line_width: 0.012, variation: 14}
  ceiling: {type: tiles, size: 0.6, color: [230, 230, 224], color2: [162, 162, 160], line_width: 0.015, variation: 3}
  door: {type: door, color: [118, 84, 56], color2: [72, 70, 68], variation: 8}
  cross_door: {type: door, color: [150, 156, 162], color2: [60, 60, 64], variation: 5}
  radiator: {type: stripes, size: 0.06, line_width: 0.02, color: [226, 226, 226], color2: [150, 150, 150]}
  # The loop and its side corridors.
  notice_sw: {type: text, color: [194, 154, 104], color2: [36, 36, 40], seed: 1}
  poster_s1: {type: poster, color: [240, 236, 226], color2: [25, 35, 90], seed: 2}
  poster_s2: {type: poster, color: [236, 226, 214], color2: [110, 30, 30], seed: 3}
  poster_s3: {type: poster, color: [226, 236, 242], color2: [20, 80, 60], seed: 24}
  notice_s: {type: text, color: [238, 238, 232], color2: [40, 60, 120], seed: 4}
  notice_se: {type: text, color: [200, 170, 110], color2: [30, 30, 35], seed: 5}
  poster_e1: {type: poster, color: [232, 240, 228], color2: [30, 90, 40], seed: 6}
  notice_e: {type: text, color: [186, 150, 100], color2: [40, 40, 45], seed: 7}
  poster_ne: {type: poster, color: [245, 235, 210], color2: [120, 60, 20], seed: 8}
  poster_n_end: {type: poster, color: [228, 232, 244], color2: [70, 30, 100], seed: 9}
  poster_n1: {type: poster, color: [244, 240, 220], color2: [20, 70, 80], seed: 10}
  notice_n: {type: text, color: [190, 160, 118], color2: [45, 35, 35], seed: 11}
  poster_n2: {type: poster, color: [238, 228, 228], color2: [90, 20, 60], seed: 12}
  board_n: {type: text, color: [246, 246, 246], color2: [150, 40, 40], seed: 13}
  poster_nw: {type: poster, color: [236, 244, 236], color2: [20, 40, 110], seed: 14}
  poster_w: {type: poster, color: [244, 236, 222], color2: [60, 90, 20], seed: 15}
  poster_w2: {type: poster, color: [230, 238, 240], color2: [90, 40, 90], seed: 23}
  notice_ss: {type: text, color: [198, 162, 112], color2: [30, 35, 40], seed: 16}
  poster_ss1: {type: poster, color: [230, 236, 246], color2: [100, 40, 20], seed: 17}
  poster_ss2: {type: poster, color: [244, 240, 230], color2: [30, 80, 90], seed: 18}
  poster_ss3: {type: poster, color: [240, 230, 236], color2: [40, 30, 80], seed: 19}
  poster_s_end: {type: poster, color: [236, 240, 220], color2: [110, 70, 20], seed: 20}
  notice_sn: {type: text, color: [240, 240, 236], color2: [30, 90, 50], seed: 21}
  poster_sn1: {type: poster, color: [246, 238, 226], color2: [80, 20, 20], seed: 22}
  # The crossing.
  poster_xw1: {type: poster, color: [240, 236, 226], color2: [20, 60, 110], seed: 31}
  notice_xw: {type: text, color: [196, 158, 106], color2: [35, 35, 40], seed: 32}
  poster_xw2: {type: poster, color: [232, 240, 228], color2: [100, 30, 50], seed: 33}
  poster_xe1: {type: poster, color: [244, 236, 216], color2: [40, 90, 30], seed: 34}
  poster_xe2: {type: poster, color: [228, 234, 244], color2: [110, 50, 20], seed: 35}
  notice_xe: {type: text, color: [244, 244, 240], color2: [120, 30, 30], seed: 36}
  poster_xe_end: {type: poster, color: [240, 228, 230], color2: [30, 30, 90], seed: 37}
  poster_xs1: {type: poster, color: [236, 244, 232], color2: [90, 60, 20], seed: 38}
  notice_xs: {type: text, color: [188, 152, 102], color2: [40, 40, 50], seed: 39}
  poster_xs2: {type: poster, color: [244, 232, 222], color2: [20, 80, 70], seed: 40}
  poster_xn1: {type: poster, color: [232, 232, 244], color2: [100, 20, 40], seed: 41}
  poster_xn2: {type: poster, color: [246, 240, 226], color2: [30, 50, 100], seed: 42}
  notice_xn: {type: text, color: [236, 236, 228], color2: [40, 70, 120], seed: 43}
  poster_xn_end: {type: poster, color: [236, 244, 236], color2: [110, 40, 20], seed: 44}
  # The twin: the same kinds of decal as the loop's, but their own.
  notice_t1: {type: text, color: [194, 154, 104], color2: [36, 36, 40], seed: 51}
  poster_t1: {type: poster, color: [240, 236, 226], color2: [25, 35, 90], seed: 52}
  poster_t2: {type: poster, color: [236, 226, 214], color2: [110, 30, 30], seed: 53}
  notice_t2: {type: text, color: [238, 238, 232], color2: [40, 60, 120], seed: 54}
  poster_t3: {type: poster, color: [232, 240, 228], color2: [30, 90, 40], seed: 55}
  notice_t_end: {type: text, color: [200, 170, 110], color2: [30, 30, 35], seed: 56}
areas:
  - {min: [-1, -1], max: [7, 1], floor: floor, ceiling: ceiling}   # south leg and its corners
  - {min: [-1, 3], max: [7, 5], floor: floor, ceiling: ceiling}    # north leg and its corners
  - {min: [-1, 1], max: [1, 3], floor: floor, ceiling: ceiling}    # west leg
  - {min: [5, 1], max: [7, 3], floor: floor, ceiling: ceiling}     # east leg
  - {min: [5, -8], max: [7, -1], floor: floor, ceiling: ceiling}   # side corridor S
  - {min: [5, 5], max: [7, 11], floor: floor, ceiling: ceiling}    # side corridor N
  - {min: [13, 1], max: [27, 3], floor: cross_floor, ceiling: ceiling}   # crossing, west-east
  - {min: [19, -5], max: [21, 1], floor: cross_floor, ceiling: ceiling}  # crossing, south arm
  - {min: [19, 3], max: [21, 9], floor: cross_floor, ceiling: ceiling}   # crossing, north arm
  - {min: [-1, -15], max: [13, -13], floor: floor, ceiling: ceiling}     # twin
walls:
  # The loop's outside with the side corridors, counter-clockwise (inside on the left):
  # hall.0 south leg's south wall (x -1..5, s = x + 1), hall.1 S's west wall (y -1..-8, s = -1 - y),
  # hall.2 S's end (y = -8), hall.3 the east wall (x = 7, y -8..11, s = y + 8), hall.4 N's end
  # (y = 11), hall.5 N's west wall (y 11..5, s = 11 - y), hall.6 north leg's north wall (x 5..-1,
  # s = 5 - x), hall.7 west leg's west wall (y 5..-1, s = 5 - y).
  - {name: hall, polyline: [[-1, -1], [5, -1], [5, -8], [7, -8], [7, 11], [5, 11], [5, 5], [-1, 5]], closed: true, skirting: 0.08}
  # The block inside the loop, clockwise (corridor on the left): block.0 faces the west leg
  # (s = y - 1), block.1 the north leg (s = x - 1), block.2 the east leg (s = 3 - y), block.3 the
  # south leg (s = 5 - x).
  - {name: block, polyline: [[1, 1], [1, 3], [5, 3], [5, 1]], closed: true, skirting: 0.08}
  # The crossing, counter-clockwise: cross.0 west arm south (s = x - 13), cross.1 south arm west
  # (s = 1 - y), cross.2 south end, cross.3 south arm east (s = y + 5), cross.4 east arm south
  # (s = x - 21), cross.5 east end, cross.6 east arm north (s = 27 - x), cross.7 north arm east
  # (s = y - 3), cross.8 north end, cross.9 north arm west (s = 9 - y), cross.10 west arm north
  # (s = 19 - x), cross.11 west end.
  - name: cross
    polyline: [[13, 1], [19, 1], [19, -5], [21, -5], [21, 1], [27, 1], [27, 3], [21, 3], [21, 9], [19, 9], [19, 3], [13, 3]]
    closed: true
    material: cross_wall
    skirting: 0.08
  # The twin, counter-clockwise: twin.0 south (s = x + 1), twin.1 east end, twin.2 north
  # (s = 13 - x), twin.3 west end.
  - {name: twin, polyline: [[-1, -15], [13, -15], [13, -13], [-1, -13]], closed: true, skirting: 0.08}
doors:
  - {wall: hall.0, at: 3.0, material: door}    # south leg, x = 2
  - {wall: hall.6, at: 2.7, material: door}    # north leg, x = 2.3
  - {wall: hall.7, at: 3.3, material: door}    # west leg, y = 1.7
  - {wall: hall.1, at: 4.6, material: door}    # S, y = -5.6
  - {wall: hall.3, at: 5.0, material: door}    # S, y = -3
  - {wall: hall.3, at: 9.3, material: door}    # south-east corner into the east leg, y = 1.3
  - {wall: hall.3, at: 14.5, material: door}   # N, y = 6.5
  - {wall: hall.5, at: 3.8, material: door}    # N, y = 7.2
  - {wall: cross.0, at: 3.6, material: cross_door}
  - {wall: cross.4, at: 1.8, material: cross_door}
  - {wall: cross.1, at: 4.3, material: cross_door}
  - {wall: cross.9, at: 1.8, material: cross_door}
  - {wall: twin.0, at: 4.5, material: door}    # x = 3.5
  - {wall: twin.0, at: 11.0, material: door}   # x = 10
  - {wall: twin.2, at: 12.0, material: door}   # x = 1
decals:
  # South leg (+x for loop and diverge).
  - {wall: hall.0, at: 1.0, bottom: 0.45, width: 1.2, height: 0.7, material: notice_sw}  # ahead on the west leg
  - {wall: hall.0, at: 2.05, bottom: 0.9, width: 0.55, height: 0.75, material: poster_s3}  # seen while turning at the south-west corner
  - {wall: hall.0, at: 5.0, bottom: 1.0, width: 0.7, height: 0.9, material: poster_s1}
  - {wall: block.3, at: 1.0, bottom: 0.9, width: 0.7, height: 0.9, material: poster_s2}
  - {wall: block.3, at: 2.8, bottom: 1.0, width: 1.2, height: 0.8, material: notice_s}
  - {wall: hall.3, at: 8.0, bottom: 0.45, width: 1.2, height: 0.7, material: notice_se}  # ahead on the south leg
  # East leg (+y for loop).
  - {wall: hall.3, at: 10.6, bottom: 0.8, width: 0.7, height: 0.9, material: poster_e1}
  - {wall: hall.3, at: 12.0, bottom: 0.2, width: 0.9, height: 0.6, material: radiator}
  - {wall: block.2, at: 1.0, bottom: 0.9, width: 1.0, height: 0.8, material: notice_e}
  - {wall: hall.4, at: 1.0, bottom: 0.6, width: 1.0, height: 1.1, material: poster_n_end}  # far ahead on the east leg
  - {wall: hall.5, at: 5.3, bottom: 0.8, width: 0.6, height: 0.8, material: poster_ne}
  # North leg (-x for loop and merge).
  - {wall: hall.6, at: 0.9, bottom: 1.0, width: 0.6, height: 0.8, material: poster_n1}
  - {wall: hall.6, at: 4.6, bottom: 1.0, width: 1.2, height: 0.8, material: notice_n}
  - {wall: block.1, at: 3.0, bottom: 0.9, width: 0.7, height: 0.9, material: poster_n2}
  - {wall: block.1, at: 1.2, bottom: 0.9, width: 1.4, height: 0.9, material: board_n}
  - {wall: hall.7, at: 1.0, bottom: 0.5, width: 1.0, height: 0.8, material: poster_nw}  # ahead on the north leg
  # West leg (-y for loop and diverge).
  - {wall: block.0, at: 1.0, bottom: 0.9, width: 0.7, height: 0.9, material: poster_w}
  - {wall: hall.7, at: 2.1, bottom: 0.9, width: 0.6, height: 0.8, material: poster_w2}
  - {wall: hall.7, at: 4.6, bottom: 0.2, width: 0.9, height: 0.6, material: radiator}
  # Side corridor S (-y for diverge).
  - {wall: hall.1, at: 2.0, bottom: 1.0, width: 1.0, height: 0.8, material: notice_ss}
  - {wall: hall.1, at: 6.3, bottom: 1.0, width: 0.6, height: 0.8, material: poster_ss2}
  - {wall: hall.3, at: 2.5, bottom: 1.0, width: 0.7, height: 0.9, material: poster_ss1}
  - {wall: hall.3, at: 6.9, bottom: 0.8, width: 0.6, height: 0.8, material: poster_ss3}
  - {wall: hall.2, at: 1.0, bottom: 0.5, width: 1.0, height: 1.0, material: poster_s_end}  # ahead in S
  # Side corridor N (-y for merge).
  - {wall: hall.3, at: 17.0, bottom: 1.0, width: 0.7, height: 0.9, material: poster_sn1}
  - {wall: hall.5, at: 2.0, bottom: 1.0, width: 1.2, height: 0.8, material: notice_sn}
  # The crossing.
  - {wall: cross.0, at: 1.5, bottom: 1.0, width: 0.7, height: 0.9, material: poster_xw1}
  - {wall: cross.10, at: 1.5, bottom: 1.0, width: 1.2, height: 0.8, material: notice_xw}
  - {wall: cross.10, at: 4.2, bottom: 0.9, width: 0.7, height: 0.9, material: poster_xw2}
  - {wall: cross.4, at: 4.2, bottom: 1.0, width: 0.7, height: 0.9, material: poster_xe1}
  - {wall: cross.6, at: 1.5, bottom: 0.9, width: 0.7, height: 0.9, material: poster_xe2}
  - {wall: cross.6, at: 3.8, bottom: 1.0, width: 1.2, height: 0.8, material: notice_xe}
  - {wall: cross.5, at: 1.0, bottom: 0.5, width: 1.0, height: 1.0, material: poster_xe_end}
  - {wall: cross.1, at: 2.0, bottom: 1.0, width: 0.7, height: 0.9, material: poster_xs1}
  - {wall: cross.3, at: 1.8, bottom: 1.0, width: 1.2, height: 0.8, material: notice_xs}
  - {wall: cross.3, at: 4.2, bottom: 0.9, width: 0.7, height: 0.9, material: poster_xs2}
  - {wall: cross.9, at: 4.3, bottom: 1.0, width: 0.7, height: 0.9, material: poster_xn1}
  - {wall: cross.7, at: 1.6, bottom: 0.9, width: 0.7, height: 0.9, material: poster_xn2}
  - {wall: cross.7, at: 3.8, bottom: 1.0, width: 1.2, height: 0.8, material: notice_xn}
  - {wall: cross.8, at: 1.0, bottom: 0.5, width: 1.0, height: 1.0, material: poster_xn_end}
  # The twin.
  - {wall: twin.0, at: 2.0, bottom: 1.0, width: 1.2, height: 0.8, material: notice_t1}
  - {wall: twin.0, at: 7.5, bottom: 1.0, width: 0.7, height: 0.9, material: poster_t1}
  - {wall: twin.2, at: 2.5, bottom: 0.9, width: 0.7, height: 0.9, material: poster_t2}
  - {wall: twin.2, at: 5.5, bottom: 1.0, width: 1.2, height: 0.8, material: notice_t2}
  - {wall: twin.2, at: 9.0, bottom: 0.9, width: 0.7, height: 0.9, material: poster_t3}
  - {wall: twin.1, at: 1.0, bottom: 0.45, width: 1.2, height: 0.7, material: notice_t_end}  # ahead
lights:
  - {name: s0, at: [0, 0]}
  - {name: s3, at: [3, 0]}
  - {name: s6, at: [6, 0]}
  - {name: n6, at: [6, 4]}
  - {name: n3, at: [3, 4]}
  - {name: n0, at: [0, 4]}
  - {name: ss1, at: [6, -3], size: [0.3, 1.2]}
  - {name: ss2, at: [6, -6], size: [0.3, 1.2]}
  - {name: sn1, at: [6, 7], size: [0.3, 1.2]}
  - {name: sn2, at: [6, 10], size: [0.3, 1.2]}
  - {name: xw1, at: [14, 2]}
  - {name: xw2, at: [17, 2]}
  - {name: xc, at: [20, 2]}
  - {name: xe1, at: [23, 2]}
  - {name: xe2, at: [26, 2]}
  - {name: xs1, at: [20, -4], size: [0.3, 1.2]}
  - {name: xs2, at: [20, -1], size: [0.3, 1.2]}
  - {name: xn1, at: [20, 5], size: [0.3, 1.2]}
  - {name: xn2, at: [20, 8], size: [0.3, 1.2]}
  - {name: t0, at: [0, -14]}
  - {name: t3, at: [3, -14]}
  - {name: t6, at: [6, -14]}
  - {name: t9, at: [9, -14]}
  - {name: t12, at: [12, -14]}
paths:
  - {name: loop, waypoints: [[1, 0], [6, 0], [6, 4], [0, 4], [0, 0], [5, 0]]}
  - {name: diverge, waypoints: [[0, 3.5], [0, 0], [6, 0], [6, -6.5]]}
  - {name: merge, waypoints: [[6, 10], [6, 4], [0.8, 4]]}
  - {name: cross_we, waypoints: [[13.8, 2], [26.2, 2]]}
  - {name: cross_sn, waypoints: [[20, -4.2], [20, 8.2]]}
  - {name: twin, waypoints: [[0, -14], [12, -14]]}
