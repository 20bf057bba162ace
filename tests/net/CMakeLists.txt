# liblo is an OSC implementation independent of oscpack: it checks our encoder's output.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
mh_add_test(mh_net_test
  SOURCES mmh_protocol_test.cpp udp_receiver_test.cpp udp_socket_test.cpp
  LIBS mh_net mh::oscpack PkgConfig::LIBLO)
# Header-only: its own executable, so it builds without the sockets and OSC libraries.
mh_add_test(mh_net_byte_reader_test SOURCES byte_reader_test.cpp)
