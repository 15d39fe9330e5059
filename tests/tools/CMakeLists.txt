# Command-line contract tests (design §3): exit codes, messages, the pipeline end to end.
foreach(case help malformed check-roundtrip pipeline bad-files too-big kill-restart)
  add_test(NAME cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE_DIR:ppm-solve>
                   ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(cli.${case} PROPERTIES LABELS "regression" TIMEOUT 300)
endforeach()
# A full disk during output (issue 9, item 5): needs root to mount a tmpfs, else skipped.
add_test(NAME cli.full-disk COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/full_disk_test.sh
                                    $<TARGET_FILE_DIR:ppm-solve>)
set_tests_properties(cli.full-disk PROPERTIES LABELS "regression" TIMEOUT 300 SKIP_RETURN_CODE 77)
