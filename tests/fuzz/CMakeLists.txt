# libFuzzer targets (INTERACT2AR_FUZZ=ON, clang): one per reader of outside input. Each links the
# framework (built with ASan + UBSan and coverage) and finds the plugins in ../plugins like the
# CLI. scripts/fuzz.sh builds them, writes their seed corpora (INTERACT2AR_FUZZ_SEEDS) and runs
# them; docs/reliability.md records the runs.
set(INTERACT2AR_FUZZ_TARGETS npy npz bvh interx experiment plugin_options stream_commands checkpoint)
foreach(name ${INTERACT2AR_FUZZ_TARGETS})
  add_executable(${name}_fuzz ${name}_fuzz.cc)
  target_link_libraries(${name}_fuzz PRIVATE interact2ar::framework)
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name}_fuzz PRIVATE INTERACT2AR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${name}_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)  # ../plugins: the plugins
  add_dependencies(${name}_fuzz interact2ar_plugins)
  interact2ar_project_warnings(${name}_fuzz)
endforeach()
# The stream's command handling lives in the CLI library.
target_link_libraries(stream_commands_fuzz PRIVATE interact2ar_cli)
list(TRANSFORM INTERACT2AR_FUZZ_TARGETS APPEND _fuzz OUTPUT_VARIABLE fuzzers)
add_custom_target(interact2ar_fuzzers)
add_dependencies(interact2ar_fuzzers ${fuzzers})
