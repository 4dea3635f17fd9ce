# The robot interface, the shared kinematics and the real Pioneer driver.
vmap_add_module(robot
  SOURCES kinematics.cc
  HEADERS robot.h kinematics.h
  PUBLIC_LIBS vmap_core)

vmap_add_test(vmap_robot_test SOURCES kinematics_test.cc LIBS vmap_robot)
