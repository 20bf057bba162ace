# Architecture checks: the include DAG of src/ (STYLE.md, "Dependencies point one way"),
# checked against the layering and the CMake dependencies each module declares.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME IncludeDag.SourceTreeFollowsTheLayers
           COMMAND Python3::Interpreter "${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py" --root "${PROJECT_SOURCE_DIR}")
  # The checker on small trees with known violations, so the check above cannot pass vacuously.
  add_test(NAME IncludeDag.CheckerReportsEachKindOfViolation
           COMMAND Python3::Interpreter "${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py" --self-test)
  set_tests_properties(IncludeDag.SourceTreeFollowsTheLayers IncludeDag.CheckerReportsEachKindOfViolation
                       PROPERTIES TIMEOUT 60 LABELS arch)
else()
  add_test(NAME IncludeDag.SourceTreeFollowsTheLayers
           COMMAND "${CMAKE_COMMAND}" -E echo "SKIPPED: python3 not found")
  set_tests_properties(IncludeDag.SourceTreeFollowsTheLayers PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
endif()
