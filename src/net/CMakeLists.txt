# mh_net: UDP sockets and addresses shared by network trackers and outputs, and the MMH
# OSC wire format (encoder/decoder) shared by the mmh-osc output and tracker, and the
# batched receive loop shared by the UDP trackers.
add_library(mh_net STATIC
  mmh_protocol.cpp
  udp_receiver.cpp
  udp_socket.cpp
)
target_include_directories(mh_net PUBLIC "${PROJECT_SOURCE_DIR}/src")
# oscpack stays private: the protocol header exposes only MotionHub types.
target_link_libraries(mh_net PUBLIC mh_core PRIVATE mh::oscpack)
mh_target_defaults(mh_net)
