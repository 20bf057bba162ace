# Browser tests of the web console: a real Chromium (Debian's package) driven by
# playwright-core against `motionhub run --http` serving the built UI.
find_program(MH_NODE node)
find_program(MH_CHROMIUM NAMES chromium chromium-browser PATHS /usr/bin)
if(MH_NODE AND MH_CHROMIUM)
  # The script itself skips (exit 0 with "SKIPPED") when web/node_modules or web/dist is
  # missing, so a checkout without `scripts/setup_web.sh` reports a skip, not a failure.
  add_test(NAME web_console_browser
           COMMAND "${MH_NODE}" "${CMAKE_CURRENT_SOURCE_DIR}/browser_test.mjs"
                   --motionhub "$<TARGET_FILE:motionhub>"
                   --chromium "${MH_CHROMIUM}"
                   --web "${PROJECT_SOURCE_DIR}/web"
                   --out "${CMAKE_CURRENT_BINARY_DIR}/web_console_browser")
  set_tests_properties(web_console_browser PROPERTIES TIMEOUT 240 SKIP_REGULAR_EXPRESSION "SKIPPED:")
else()
  add_test(NAME web_console_browser
           COMMAND "${CMAKE_COMMAND}" -E echo "SKIPPED: node or chromium not found (run scripts/setup_web.sh)")
  set_tests_properties(web_console_browser PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
endif()
