# liblo is an OSC implementation independent of oscpack: it checks our encoder's output.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
mh_add_test(mh_net_test
  SOURCES mmh_protocol_test.cpp udp_receiver_test.cpp udp_socket_test.cpp
  LIBS mh_net mh::oscpack PkgConfig::LIBLO)
