# navd.yaml: the configuration of navd on the robot (install as /etc/navd/navd.yaml, then
# edit it). Generated with its defaults by `navd config --example` from the key table in
# libmap/daemon/config_keys.cc; docs/configuration.md lists every key. Every setting is also
# a command-line option of the same name (--camera-timeout-ms 300) of the commands that read
# it, and the command line wins over this file. Keys may be written with '-' or '_'. Unknown
# keys are errors.

# --- Connections ----------------------------------------------------------------------------------
# Robot URL: arcos:/dev/ttyS0[@9600] (serial), arcos-tcp:HOST:PORT (MobileSim on 8101, serial-to-TCP
# bridges), sim or none (dry run: logs the commands)
robot: none
# Camera URL: v4l2:/dev/video0[@640x480], cv:SOURCE (any OpenCV VideoCapture source), video:FILE,
# dir:FOLDER[@FPS] (a folder of images) or sim
camera: ""
# Replay rate of dir: and video: cameras, frames/s (0 = the source's own; dir: 15); --fps on the
# command line
camera-fps: 0
# Camera calibration YAML (OpenCV or ROS, as for mapctl import); must match the map's camera
calibration: ""

# --- The map and the route ------------------------------------------------------------------------
# Map database
db: ""
# Route to repeat (empty: navd run waits for the operator's `run ROUTE` on its socket)
route: ""

# --- Navigation -----------------------------------------------------------------------------------
# Feature family to navigate with: mi, lines or lines+points (empty = the route's own)
features: ""
# Lines + points: how the two families' laws combine, weighted (7.7) or least-squares (7.10)
law: weighted
# Gain lambda of the visual servoing laws
servo-gain: 1
# Forward speed, m/s
cruise-speed: 0.15
# Forward speed while the commanded turn is fast (above tuning law.turn-omega), m/s
turn-speed: 0.08
# Fastest turn the servoing commands, rad/s
servo-max-omega: 0.6
# Fastest change of the commanded turn, rad/s^2
servo-max-omega-rate: 1.5
# Time constant of the low-pass filter on the commanded turn, s (0 = off: the law's omega as it
# comes)
servo-filter-seconds: 0.3
# Localization is lost after the view shares too little with the key images for this long; the robot
# stops, s
lost-seconds: 1.5
# After a stop for lost (and before the first frame localizes) relocalization is tried for this long
# before the run fails, s
relocalize-seconds: 3
# End the run when the camera delivers nothing for this long (the robot stops after
# camera-timeout-ms already), ms
camera-lost-ms: 3000
# After a run stay up, robot stopped, for the operator's next `run ROUTE` (always without a route)
serve: false

# --- Operation ------------------------------------------------------------------------------------
# Operator socket (JSON lines, mode 0600): navd status, pause, resume and stop talk to it
socket: /run/navd/navd.sock
# Log level (stderr; journald under systemd): debug, info, warn or error
log-level: info
# Stop a run or a teach recording after this long, s (0 = no limit)
max-seconds: 0

# --- Safety ---------------------------------------------------------------------------------------
# Stop when the camera delivers no frame for this long, ms
camera-timeout-ms: 200
# Stop when a front sonar reads less than this, m
stop-distance: 0.35
# Slow down when a front sonar reads less than this, m
slow-distance: 0.8
# Forward speed scale at the stop distance (1 at the slow distance)
slow-scale: 0.25
# An obstacle stop ends after the way is clear this long, s
obstacle-clear: 1
# Sonar discs that look ahead (0 = left ... 7 = right; the side discs see walls), e.g. 2,3,4,5
front-sonars: "1,2,3,4,5,6"
# Stop when the robot reports a wheel stall
stop-on-stall: true
# Stop when the robot reports no state for this long, ms
robot-timeout-ms: 1000

# --- Limits ---------------------------------------------------------------------------------------
# Fastest forward speed ever commanded, m/s
max-v: 0.75
# Fastest turn ever commanded, rad/s
max-omega: 1.745
# Forward acceleration, m/s^2
max-accel: 0.3
# Forward deceleration, m/s^2
max-decel: 0.3
# ARCOS: drive with VEL2 (wheel speeds) instead of VEL + RVEL
vel2: false

# --- Teach recording (navd record --robot) --------------------------------------------------------
# Output folder (frames/, odometry.csv, camera.yaml)
out: ""
# Replace an earlier recording in the output folder
force: false
# Fastest forward speed from the keyboard (5 steps), m/s; --speed on the command line
teach-speed: 0.3
# Fastest turn from the keyboard (5 steps), rad/s
teach-turn-rate: 0.5
# Joystick device, used when present (empty = never)
joystick: /dev/input/js0

# --- tuning (navd run, replay, bench-sim) ---------------------------------------------------------
# The method's tuned constants, by section (docs/configuration.md lists them;
# docs/navigation-journal.md says why each has its value). On the command line: --tuning
# SECTION.KEY=VALUE. Uncomment `tuning:`, a section and a key to change it.
# tuning:
#   # Initial localization and relocalization
#   localization:
#     # The key images whose shortlist descriptor correlates best with the view are scored fully,
#     # this many (0 = every key image, the thesis)
#     shortlist: 8
#     # Lines families: where the shortlist's best shares fewer features than this, every key image
#     # is scored (0 = never)
#     shortlist-min-matches: 40
#     # The best key image must share at least this many features (lines: matched lines, lines +
#     # points: and verified ORB points)
#     min-initial-matches: 12
#     # MI: the best key image must reach this normalized MI
#     min-initial-mi-ratio: 0.2
#     # Lines families: a key image's score is weighted by exp(-ln(s)^2 / (2 sigma^2)), s the scale
#     # of the pattern it shares with the view (0 = the plain count)
#     scale-sigma: 0.2
#     # MI: key images are scored by their verified ORB points, by MI only where the points' best
#     # shares fewer than min-initial-matches
#     mi-initial-points: true
#     # MI: key images are scored by occlusion-robust MI (tiles far below the median, or flat, left
#     # out) instead of the whole image's
#     robust-mi-initial: true
#     # Relocalization after lost scores only the key images within this many of the I_P where the
#     # route was lost (0 = the whole route)
#     relocalize-window: 4
#   # Successive localization
#   switching:
#     # A switch criterion must hold on this many consecutive frames
#     switch-frames: 2
#     # MI: epsilon of the normalized-MI switch rule (5.2.3.1)
#     mi-epsilon: 0.15
#     # MI: "MI with I_NN above MI with I_N" counts only where MI with I_NN reaches this
#     mi-higher-floor: 0.225
#     # The three-view criterion counts only where its left side has this many lines
#     min-three-view: 20
#     # The two-view criterion counts only where its left side has this many features
#     min-two-view: 12
#     # Both criteria hold where their left side exceeds the right by this fraction (0 = the
#     # thesis's >)
#     switch-margin: 0.1
#     # Lines + points: "the camera is ahead of I_N's place" (the essential matrix of at least this
#     # many of I_N's corners tracked into the view) replaces the three-view rule
#     min-pose-points: 25
#     # After a switch the next waits until the odometry has covered this fraction of the distance
#     # to the next switch's expected place (0 = off)
#     min-switch-fraction: 0.5
#     # ... but never more than this, m
#     max-switch-wait-m: 0.25
#     # Lines families: no image rule by the time the odometry since the last switch exceeds this
#     # times the edge's taught length plus odometry-switch-margin-m: switch on odometry (0 = off)
#     odometry-switch-factor: 1.5
#     # The margin of odometry-switch-factor, m
#     odometry-switch-margin-m: 0.15
#     # An image rule may not put I_P further along the route than the odometry since the last
#     # localization allows (its place give or take half its edge, plus the odometry times 1 +
#     # odometry-bound-rate, plus odometry-bound-margin-m)
#     odometry-bound: true
#     # The odometry's error allowed by odometry-bound, per metre driven
#     odometry-bound-rate: 0.15
#     # The margin of odometry-bound, m
#     odometry-bound-margin-m: 0.3
#   # The place along the edge
#   place:
#     # MI: the place from the view's zoom towards both I_P and I_N (false: the zoom towards I_N
#     # against the edge's own zoom)
#     mi-place-both-keys: true
#     # Lines + points: where the lines do not measure the place, the corners' expansion does
#     corner-place: true
#     # A pair of corners of I_P and I_N met in the view counts for the corners' place only within
#     # this many pixels (Sampson) of the edge's two-view geometry, px (0 = off)
#     corner-pair-epipolar-px: 4
#     # Lines + points, where the place is known: this many corner measures in a row that the gate
#     # leaves out and that agree with each other re-set it (0 = never)
#     place-recover-votes: 6
#     # The turned first tracks (turned-first-track-rad) trust the two images' shift only where the
#     # phase correlation's peak response is above this
#     view-rotation-min-response: 0.05
#   # Lost, and views that ran ahead
#   progress:
#     # Lost: the features shared with I_N and I_NN both under this (lines families; or half the
#     # richer key image's features where that is lower) for lost-seconds
#     lost-max-shared: 6
#     # MI: lost where the normalized MI with I_N and I_NN is under this
#     lost-mi-ratio: 0.1
#     # Runs without odometry: where the view shares little with I_N and I_NN, the key images up to
#     # this many past I_NN are scored and the navigator moves on to the one the view has run ahead
#     # to (0 = off)
#     view-ahead-window: 3
#     # ... where the view shares under this fraction of I_N's features with I_N and I_NN for
#     # switch-frames frames
#     view-ahead-fraction: 0.25
#     # ... and a key image scores this many times I_N and I_NN
#     view-ahead-ratio: 2
#   # The control laws
#   law:
#     # Weight of the error to I_N (h1 for lines, g1 for points)
#     h1: 0.7
#     # Weight of the error to I_NN
#     h2: 0.3
#     # Guard on J_a (6.13)
#     epsilon: 0.01
#     # The lines' law (6.13): robust (per line, outliers rejected) or centroid (the thesis's)
#     lines-form: robust
#     # The points' law (7.6): centroid (the thesis's) or robust (per corner, as the lines' robust
#     # form)
#     points-form: centroid
#     # How the least squares (7.10) weighs the two families: precision (each by its features'
#     # count, Jacobian and residual scale) or jacobian (by the squared Jacobians, the thesis's)
#     least-squares: precision
#     # Floor of the robust forms' residual scale, normalized units
#     robust-scale-floor: 0.003
#     # The lines' law uses the three-view set (6.2.3.2) where at least this many lines survive it,
#     # else the lines matched in I_N and in I_NN separately
#     min-three-view: 8
#     # The taught path's curvature (the key images' odometry) times v is added to the law's omega
#     curvature-feedforward: true
#     # Above this |omega| the robot is turning: forward speed turn-speed, rad/s
#     turn-omega: 0.05
#   # Lines profile
#   lines:
#     # Where the place along the edge is known, this fraction of the law's look-ahead (it steers
#     # for I_N and I_NN, ahead of the robot) is taken out (0 = off)
#     lead-fraction: 0.5
#     # ... and the law aims this far ahead of the place instead, m
#     lead-aim-m: 0
#     # MI where the place is not known, in turns: this fraction of the look-ahead taken out at half
#     # the edge plus the odometry since the switch (0 = off)
#     lead-halfway: 0
#     # Where the place is known, a switch waits while the place is more than (1 - this) of the edge
#     # (and 3 cm) short of I_N (0 = no veto)
#     expansion-veto: 0.75
#     # Where the place is known, an image switch before I_N's place keeps the robot that far behind
#     # the new I_P (false: the difference is dropped)
#     carry-early-switch: true
#     # Lines + points: where the two images' shift shows the view turned from a key image by more
#     # than this, its corners' first track is also made from where that rotation puts them, rad (0
#     # = off)
#     turned-first-track-rad: 0
#     # The lines' robust law: an I_NN line weighs at most this many times an I_N line (0 = no
#     # bound)
#     nn-line-cap: 0
#     # Pull of the odometry's place along the edge towards the view's measure of it, per frame
#     # (lines: the expansion of near-vertical lines and corners; MI: the zoom; 0 = off)
#     place-gain: 0.5
#     # For this much odometry after a measure the place is trusted, m
#     place-trust-m: 3
#   # Lines + points profile, weighted law
#   lines-points-weighted:
#     # Where the place along the edge is known, this fraction of the law's look-ahead (it steers
#     # for I_N and I_NN, ahead of the robot) is taken out (0 = off)
#     lead-fraction: 0.75
#     # ... and the law aims this far ahead of the place instead, m
#     lead-aim-m: 0.04
#     # MI where the place is not known, in turns: this fraction of the look-ahead taken out at half
#     # the edge plus the odometry since the switch (0 = off)
#     lead-halfway: 0
#     # Where the place is known, a switch waits while the place is more than (1 - this) of the edge
#     # (and 3 cm) short of I_N (0 = no veto)
#     expansion-veto: 0.85
#     # Where the place is known, an image switch before I_N's place keeps the robot that far behind
#     # the new I_P (false: the difference is dropped)
#     carry-early-switch: false
#     # Lines + points: where the two images' shift shows the view turned from a key image by more
#     # than this, its corners' first track is also made from where that rotation puts them, rad (0
#     # = off)
#     turned-first-track-rad: 0.08
#     # The lines' robust law: an I_NN line weighs at most this many times an I_N line (0 = no
#     # bound)
#     nn-line-cap: 2
#     # Pull of the odometry's place along the edge towards the view's measure of it, per frame
#     # (lines: the expansion of near-vertical lines and corners; MI: the zoom; 0 = off)
#     place-gain: 0.5
#     # For this much odometry after a measure the place is trusted, m
#     place-trust-m: 3
#   # Lines + points profile, least squares
#   lines-points-least-squares:
#     # Where the place along the edge is known, this fraction of the law's look-ahead (it steers
#     # for I_N and I_NN, ahead of the robot) is taken out (0 = off)
#     lead-fraction: 0.75
#     # ... and the law aims this far ahead of the place instead, m
#     lead-aim-m: 0.04
#     # MI where the place is not known, in turns: this fraction of the look-ahead taken out at half
#     # the edge plus the odometry since the switch (0 = off)
#     lead-halfway: 0
#     # Where the place is known, a switch waits while the place is more than (1 - this) of the edge
#     # (and 3 cm) short of I_N (0 = no veto)
#     expansion-veto: 0.75
#     # Where the place is known, an image switch before I_N's place keeps the robot that far behind
#     # the new I_P (false: the difference is dropped)
#     carry-early-switch: true
#     # Lines + points: where the two images' shift shows the view turned from a key image by more
#     # than this, its corners' first track is also made from where that rotation puts them, rad (0
#     # = off)
#     turned-first-track-rad: 0
#     # The lines' robust law: an I_NN line weighs at most this many times an I_N line (0 = no
#     # bound)
#     nn-line-cap: 0
#     # Pull of the odometry's place along the edge towards the view's measure of it, per frame
#     # (lines: the expansion of near-vertical lines and corners; MI: the zoom; 0 = off)
#     place-gain: 0.5
#     # For this much odometry after a measure the place is trusted, m
#     place-trust-m: 3
#   # MI profile
#   mi:
#     # Where the place along the edge is known, this fraction of the law's look-ahead (it steers
#     # for I_N and I_NN, ahead of the robot) is taken out (0 = off)
#     lead-fraction: 0.625
#     # ... and the law aims this far ahead of the place instead, m
#     lead-aim-m: 0
#     # MI where the place is not known, in turns: this fraction of the look-ahead taken out at half
#     # the edge plus the odometry since the switch (0 = off)
#     lead-halfway: 0.4
#     # Where the place is known, a switch waits while the place is more than (1 - this) of the edge
#     # (and 3 cm) short of I_N (0 = no veto)
#     expansion-veto: 0.75
#     # Where the place is known, an image switch before I_N's place keeps the robot that far behind
#     # the new I_P (false: the difference is dropped)
#     carry-early-switch: true
#     # Lines + points: where the two images' shift shows the view turned from a key image by more
#     # than this, its corners' first track is also made from where that rotation puts them, rad (0
#     # = off)
#     turned-first-track-rad: 0
#     # The lines' robust law: an I_NN line weighs at most this many times an I_N line (0 = no
#     # bound)
#     nn-line-cap: 0
#     # Pull of the odometry's place along the edge towards the view's measure of it, per frame
#     # (lines: the expansion of near-vertical lines and corners; MI: the zoom; 0 = off)
#     place-gain: 0.3
#     # For this much odometry after a measure the place is trusted, m
#     place-trust-m: 6
