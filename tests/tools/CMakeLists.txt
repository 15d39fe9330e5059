# Command-line contract tests (design §3): exit codes, messages, the pipeline end to end.
foreach(case help malformed check-roundtrip pipeline bad-files too-big kill-restart)
  add_test(NAME cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE_DIR:ppm-solve>
                   ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(cli.${case} PROPERTIES LABELS "regression" TIMEOUT 300)
endforeach()
