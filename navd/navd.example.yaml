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
route: ""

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

# --- teach recording (navd record --robot) -----------------------------------------------------
out: ""
force: false
# Stop recording after this long, s (0 = until the operator presses q or Ctrl-C).
max-seconds: 0
# Fastest forward speed and turn from the keyboard (5 steps each), m/s and rad/s.
teach-speed: 0.3
teach-turn-rate: 0.5
# Joystick, used when present ("" = never).
joystick: /dev/input/js0
