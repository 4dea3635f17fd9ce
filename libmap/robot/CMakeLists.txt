# The robot interface, the shared kinematics and the real Pioneer 3-DX ARCOS driver
# (arcos_*: packet framing, SIP decoding, serial/TCP transport, the Robot implementation).
vmap_add_module(robot
  SOURCES kinematics.cc arcos_packet.cc arcos_sip.cc arcos_transport.cc arcos_robot.cc
          arcos_url.cc
  HEADERS robot.h kinematics.h arcos_packet.h arcos_sip.h arcos_transport.h arcos_robot.h
          arcos_url.h
  PUBLIC_LIBS vmap_core Threads::Threads)

vmap_add_test(vmap_robot_test SOURCES kinematics_test.cc LIBS vmap_robot)
vmap_add_test(vmap_arcos_packet_test SOURCES arcos_packet_test.cc LIBS vmap_robot)
vmap_add_test(vmap_arcos_sip_test SOURCES arcos_sip_test.cc LIBS vmap_robot)
# A fake ARCOS robot (pty or loopback TCP) for tests, here and in navd's end-to-end tests.
# Test-only: not installed, not part of vmap::map.
if(VMAP_BUILD_TESTS)
  add_library(vmap_arcos_fake STATIC arcos_fake_robot_test_util.cc)
  target_link_libraries(vmap_arcos_fake PUBLIC vmap_robot PRIVATE vmap_warnings)
endif()

# The driver against the fake robot on a pseudo-terminal and on loopback TCP.
vmap_add_test(vmap_arcos_robot_test SOURCES arcos_robot_test.cc LIBS vmap_arcos_fake vmap_robot)
