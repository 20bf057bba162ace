mh_add_test(hub_test SOURCES hub_test.cpp event_loop_test.cpp skeleton_ids_test.cpp waker_test.cpp LIBS mh_hub)
mh_add_test(hub_bone_alignment_test SOURCES hub_bone_alignment_test.cpp LIBS mh_hub mh_tracker_synthetic)
