# navd.yaml: the configuration of navd on the robot (install as /etc/navd/navd.yaml).
# Every key is also a command-line option of the same name (--camera-timeout-ms 300), and the
# command line wins over this file. Keys may be written with '-' or '_'. Unknown keys are errors.

# --- connections ------------------------------------------------------------------------------
# Robot: arcos:/dev/ttyS0[@9600] (serial), arcos-tcp:HOST:PORT (MobileSim/AMRISim on 8101,
# serial-to-TCP bridges), sim (the simulator) or none (dry run: logs the commands).
robot: arcos:/dev/ttyS0
# Camera: v4l2:/dev/video0[@640x480], cv:SOURCE (any OpenCV VideoCapture source, e.g. a
# GStreamer pipeline), video:FILE, dir:FOLDER[@FPS] (replay a folder of images) or sim.
camera: v4l2:/dev/video0@640x480
# Replay rate of dir: and video: cameras, frames/s (0 = the source's own; dir: defaults to 15).
camera-fps: 0
# Calibration (OpenCV or ROS YAML, as for mapctl import); must match the camera of the map.
calibration: /etc/navd/camera.yaml

# --- the map ----------------------------------------------------------------------------------
db: /var/lib/navd/map.db
# The route navd run drives; "" = none: navd waits for the operator (navd's socket: run ROUTE).
route: ""

# --- navigation (navd run) ----------------------------------------------------------------------
# Feature family: mi, lines or lines+points ("" = the family the route was mapped with).
features: ""
# lines+points: weighted (7.7) or least-squares (7.10) combination of the two laws.
law: weighted
# Lines+points least squares: precision (each family weighed by its features' count, Jacobian and
# residual scale) or jacobian (by the squared Jacobians, the thesis's (7.10)).
least-squares-weights: precision
# Lines law (6.13): robust (each line's error, wrong matches rejected) or centroid (the thesis's).
lines-law: robust
# Lines+points: the points' law (7.6), centroid (the thesis's) or robust (per corner, outliers rejected).
points-law: centroid
# MI: occlusion-robust MI (image tiles that disagree left out) for initial localization
# (robust-mi-initial) and for the law (robust-mi).
robust-mi-initial: true
# MI: initial localization by the key images' verified ORB points (by MI where they share too few).
mi-initial-points: true
robust-mi: false
# The place along the edge by the view's expansion (lines families: vertical lines; MI: the zoom
# of the view) pulls the odometry since the last switch by this gain per frame (0 = off); lines
# families: where that place is known, this fraction of the law's look-ahead is taken out (0 =
# off) and the law aims lead-aim m ahead of the place instead; lines+points, then lines.
expansion-gain: 0.5
# MI: its own pull towards the zoom's place, per frame, where expansion-gain is on.
mi-expansion-gain: 0.3
# MI: the zoom's place from the view's zoom towards both I_P and I_N (off: towards I_N against the
# edge's zoom between the two key images).
mi-place-both-keys: true
# Lines+points: where the lines do not measure that place, the corners' expansion does.
corner-place: true
# Lines+points: a pair of corners of I_P and I_N counts for that place only within this many pixels
# of the two key images' epipolar geometry (0 = off).
corner-pair-epipolar-px: 4
# Lines+points: look for a key image's corners first where the taught rotation puts them (off: the
# law and its look-ahead are measured without it).
predict-key-rotation: false
# Lines+points: the same from the rotation the two images' shift shows (phase correlation); where its
# peak is weak, as predict-key-rotation says.
view-key-rotation: false
# Lines+points least squares: where the two images' shift shows the view turned from a key image by
# more than this, rad, its corners are first tracked from no motion and from where that rotation puts
# them, each keeping the better match (0 = off).
turned-first-track: 0
# Lines+points weighted: the same for the weighted law.
weighted-turned-first-track: 0.08
# Lines and lines+points least squares: in the lines' robust law an I_NN line weighs at most this
# many times an I_N line (0 = no bound).
nn-line-cap: 0
# Lines+points weighted: the same for the weighted law's lines term.
weighted-nn-line-cap: 2
# Lines+points: the corners' place needs corner pairs of at least this many scene points (0 = off).
corner-place-min-corners: 0
# Lines+points: where the place along the edge is known, this many corner measures in a row that its
# gate leaves out and that agree with each other re-set it (0 = never).
place-recover-votes: 6
# Lines+points least squares: the look-ahead is taken out only where the lines measured the place
# (off: wherever the place is known).
least-squares-lead-lines-only: false
# Lines, and lines+points least squares: an image switch before I_N's place keeps the robot behind
# the new I_P, as MI's do (the weighted law drops it).
carry-early-switch: true
# The taught path's curvature fed forward is added after the omega low-pass filter, not before it.
feedforward-past-filter: false
# Lines+points weighted, which drops it: where the place is known, an image switch waits while the
# place is more than 1 - this of the edge (and 3 cm) short of I_N (the other laws 0.75).
weighted-expansion-veto: 0.85
lead-compensation: 0.75
lead-aim: 0.04
lead-compensation-lines: 0.5
lead-aim-lines: 0
# MI: the same where the view registers with I_N (normalized MI 0.5 or more).
lead-compensation-mi: 0.625
lead-aim-mi: 0
# MI in turns where the place is not known: the same, at half the edge plus the odometry since the
# switch (its rule holds I_P and I_N from about the middle of the one edge to the middle of the next).
lead-compensation-mi-halfway: 0.4
# Forward speed, and while turning, m/s; gain and fastest turn of the servoing law (rad/s).
cruise-speed: 0.15
turn-speed: 0.08
servo-gain: 1
servo-max-omega: 0.6
# Lost after lost-seconds with too few features shared with the key images; then relocalize
# for relocalize-seconds before the run fails (robot stopped).
lost-seconds: 1.5
relocalize-seconds: 3
# Runs without odometry (a replayed recording): where the view shares little
# with I_N and I_NN (a fast turn, blurred frames), the key images up to this many past I_NN are
# scored and the navigator moves on to the one the view has run ahead to (0 = off).
view-ahead-window: 3
# A run ends when the camera delivers nothing for this long, ms (the robot stops after
# camera-timeout-ms already).
camera-lost-ms: 3000
# After a run stay up, robot stopped, waiting for the operator's next `run ROUTE`.
serve: true

# --- operation --------------------------------------------------------------------------------
# Operator socket (JSON lines; mode 0600): navd status / pause / resume / stop talk to it.
socket: /run/navd/navd.sock
# debug, info, warn or error (stderr; journald under systemd).
log-level: info

# --- safety -----------------------------------------------------------------------------------
# Stop when the camera delivers no frame for this long, ms.
camera-timeout-ms: 200
# Stop when a front sonar reads less than this, m; slow down under slow-distance, down to
# slow-scale of the speed at stop-distance. An obstacle stop ends after obstacle-clear s clear.
stop-distance: 0.35
slow-distance: 0.8
slow-scale: 0.25
obstacle-clear: 1
# Sonar discs that look ahead (0 = left, 7 = right; the side discs see walls).
front-sonars: [1, 2, 3, 4, 5, 6]
stop-on-stall: true
# Stop when the robot reports no state for this long, ms.
robot-timeout-ms: 1000
# Limits on every command (m/s, rad/s, m/s^2).
max-v: 0.75
max-omega: 1.745
max-accel: 0.3
max-decel: 0.3
# ARCOS: VEL2 (wheel speeds) instead of VEL + RVEL.
vel2: false

# Stop a run, or a teach recording, after this long, s (0 = no limit: a recording runs until the
# operator presses q or Ctrl-C).
max-seconds: 0

# --- teach recording (navd record --robot) -----------------------------------------------------
out: ""
force: false
# Fastest forward speed and turn from the keyboard (5 steps each), m/s and rad/s.
teach-speed: 0.3
teach-turn-rate: 0.5
# Joystick, used when present ("" = never).
joystick: /dev/input/js0
