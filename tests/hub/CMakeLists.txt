mh_add_test(hub_test SOURCES hub_test.cpp skeleton_ids_test.cpp waker_test.cpp LIBS mh_hub)
