include(GoogleTest)

# Include flags a plugin compiled by hand needs (the new-plugin scaffold test builds one).
set(INTERACT2AR_TORCH_INCLUDE_FLAGS "")
foreach(dir ${TORCH_INCLUDE_DIRS})
  if(NOT dir STREQUAL "/usr/include")  # a default system folder: naming it breaks #include_next
    string(APPEND INTERACT2AR_TORCH_INCLUDE_FLAGS " -isystem ${dir}")
  endif()
endforeach()

# Every test runs with plain progress lines, and with OpenMP threads that sleep instead of spinning
# while they wait: `ctest -j2` runs two torch processes on two cores, and spinning threads would
# take each other's cores (the numbers are the same either way; only the waiting differs).
# (Two properties of one value each: a list value would not survive gtest_discover_tests.)
set(INTERACT2AR_TEST_PROPERTIES ENVIRONMENT "INTERACT2AR_PROGRESS=plain" ENVIRONMENT_MODIFICATION "OMP_WAIT_POLICY=set:PASSIVE")

# interact2ar_add_test(<name> SOURCES ... [LIBRARIES ...] [DEFINITIONS ...] [PER_TEST])
#
# A suite is one CTest test that runs the whole executable: starting a process that loads
# libtorch costs more than most unit tests themselves, so one process per suite. PER_TEST suites
# (long tests: the command line, the training jobs) are split into one CTest test per GoogleTest
# test instead, so that `ctest -j` runs them side by side.
function(interact2ar_add_test name)
  cmake_parse_arguments(ARG "PER_TEST" "" "SOURCES;LIBRARIES;DEFINITIONS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${INTERACT2AR_MALLOC_LIBS} interact2ar::framework GTest::gtest GTest::gtest_main ${ARG_LIBRARIES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ${ARG_DEFINITIONS})
  # One PCH, the first suite's, for all of them: each copy costs ~100 MB of disk and a compile.
  get_property(pch_owner GLOBAL PROPERTY INTERACT2AR_TEST_PCH_OWNER)
  if(pch_owner)
    target_precompile_headers(${name} REUSE_FROM ${pch_owner})
  else()
    target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <nlohmann/json.hpp>)
    set_property(GLOBAL PROPERTY INTERACT2AR_TEST_PCH_OWNER ${name})
  endif()
  interact2ar_project_warnings(${name})
  if(ARG_PER_TEST)
    gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                         PROPERTIES ${INTERACT2AR_TEST_PROPERTIES})
  else()
    add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(${name} PROPERTIES ${INTERACT2AR_TEST_PROPERTIES})
  endif()
endfunction()

add_subdirectory(bad_plugins)
add_subdirectory(user_plugin)

interact2ar_add_test(framework_tests
  SOURCES
    framework/errors_test.cc
    framework/options_test.cc
    framework/experiment_test.cc
    framework/support_test.cc
    framework/memory_strategy_test.cc)

interact2ar_add_test(plugin_registry_tests
  SOURCES framework/plugin_registry_test.cc
  DEFINITIONS
    BAD_PLUGIN_DIR="${INTERACT2AR_BAD_PLUGIN_DIR}"
    PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}"
    MEMORY_REGULAR_PLUGIN="$<TARGET_FILE:interact2ar_memory_regular>")
add_dependencies(plugin_registry_tests interact2ar_plugins interact2ar_bad_plugins)

interact2ar_add_test(memory_plugin_tests
  SOURCES
    plugins/memories/memory_plugin_test_util.cc
    plugins/memories/none_test.cc
    plugins/memories/regular_test.cc
    plugins/memories/mixed_test.cc
  DEFINITIONS
    MEMORY_NONE_PLUGIN="$<TARGET_FILE:interact2ar_memory_none>"
    MEMORY_REGULAR_PLUGIN="$<TARGET_FILE:interact2ar_memory_regular>"
    MEMORY_MIXED_PLUGIN="$<TARGET_FILE:interact2ar_memory_mixed>")
add_dependencies(memory_plugin_tests interact2ar_plugins)

interact2ar_add_test(cli_tests PER_TEST
  SOURCES cli/cli_test.cc cli/stream_io_test.cc
  LIBRARIES interact2ar_cli
  DEFINITIONS
    INTERACT2AR_EXE="$<TARGET_FILE:interact2ar>"
    SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    USER_PLUGIN_DIR="${INTERACT2AR_USER_PLUGIN_DIR}"
    BAD_PLUGIN_DIR="${INTERACT2AR_BAD_PLUGIN_DIR}"
    PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}"
    CXX_COMPILER="${CMAKE_CXX_COMPILER}"
    FRAMEWORK_INCLUDE="${PROJECT_SOURCE_DIR}/framework/include"
    TORCH_INCLUDES="${INTERACT2AR_TORCH_INCLUDE_FLAGS}"
    FRAMEWORK_LIBRARY="$<TARGET_FILE:interact2ar_core>")
add_dependencies(cli_tests interact2ar interact2ar_user_plugins interact2ar_bad_plugins)


# numpy interop tests use Debian's Python (python3-numpy), whatever python3 is first on PATH.
find_program(INTERACT2AR_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
interact2ar_add_test(io_tests
  SOURCES io/npy_test.cc
  DEFINITIONS PYTHON3="${INTERACT2AR_PYTHON3}")

interact2ar_add_test(data_tests SOURCES data/interx_test.cc)

interact2ar_add_test(motion_tests
  SOURCES
    motion/rotations_test.cc
    motion/kinematics_test.cc
    motion/export_test.cc
    motion/quality_test.cc
    motion/statistics_test.cc
    motion/ground_frame_test.cc
  DEFINITIONS PYTHON3="${INTERACT2AR_PYTHON3}" GLTF_CHECK_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/motion/gltf_check.py"
              GLTF_VALIDATE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/motion/gltf_validate.js")

interact2ar_add_test(render_tests SOURCES render/render_test.cc render/viewer_test.cc)

interact2ar_add_test(synth_tests
  SOURCES
    synth/rig_test.cc
    synth/gait_test.cc
    synth/gesture_test.cc
    synth/choreography_test.cc
    synth/plausibility_test.cc
    synth/actions_test.cc
    synth/dataset_test.cc
  LIBRARIES TBB::tbb)

interact2ar_add_test(text_tests SOURCES text/text_test.cc text/contrastive_pretraining_test.cc)

interact2ar_add_test(diffusion_tests SOURCES diffusion/diffusion_test.cc diffusion/losses_test.cc diffusion/prediction_test.cc generation/data_reference_test.cc)

interact2ar_add_test(autoregressive_tests
  SOURCES diffusion/autoregressive_test.cc
  DEFINITIONS PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}")
add_dependencies(autoregressive_tests interact2ar_plugins)

interact2ar_add_test(denoiser_plugin_tests
  SOURCES plugins/denoisers/denoiser_test.cc
  DEFINITIONS
    DENOISER_INTERGEN_PLUGIN="$<TARGET_FILE:interact2ar_denoiser_intergen>"
    DENOISER_MULTIHEAD_PLUGIN="$<TARGET_FILE:interact2ar_denoiser_multihead>")
add_dependencies(denoiser_plugin_tests interact2ar_plugins)

# The PyTorch twin of the denoisers (scripts/pytorch_twin.py) on small toolkit checkpoints.
interact2ar_add_test(pytorch_twin_tests
  SOURCES plugins/denoisers/pytorch_twin_test.cc
  DEFINITIONS PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}" PYTHON3="${INTERACT2AR_PYTHON3}"
              TWIN_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/pytorch_twin.py")
add_dependencies(pytorch_twin_tests interact2ar_plugins)

interact2ar_add_test(text_encoder_plugin_tests
  SOURCES plugins/text_encoders/glove_transformer_test.cc
  DEFINITIONS TEXT_GLOVE_TRANSFORMER_PLUGIN="$<TARGET_FILE:interact2ar_text_glove_transformer>")
add_dependencies(text_encoder_plugin_tests interact2ar_plugins)

interact2ar_add_test(postprocess_plugin_tests
  SOURCES plugins/postprocess/foot_contact_ceres_test.cc
  DEFINITIONS POSTPROCESS_FOOT_CONTACT_CERES_PLUGIN="$<TARGET_FILE:interact2ar_postprocess_foot_contact_ceres>")
add_dependencies(postprocess_plugin_tests interact2ar_plugins)

interact2ar_add_test(evaluation_tests
  SOURCES evaluation/metrics_test.cc evaluation/metrics_reference_test.cc evaluation/report_test.cc
  DEFINITIONS PYTHON3="${INTERACT2AR_PYTHON3}" METRICS_REFERENCE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/evaluation/metrics_reference.py")

interact2ar_add_test(training_tests PER_TEST
  SOURCES training/training_parts_test.cc training/train_job_test.cc training/distributed_test.cc training/data_parallel_test.cc
  DEFINITIONS PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}" DISTRIBUTED_WORKER="$<TARGET_FILE:distributed_worker>"
              INTERACT2AR_EXE="$<TARGET_FILE:interact2ar>")
add_dependencies(training_tests interact2ar_plugins interact2ar)

# One rank of a c10d group, started twice by training/distributed_test.cc.
add_executable(distributed_worker training/distributed_worker.cc)
target_link_libraries(distributed_worker PRIVATE interact2ar::training)
interact2ar_project_warnings(distributed_worker)

interact2ar_add_test(evaluator_plugin_tests
  SOURCES plugins/evaluators/evaluator_test.cc
  DEFINITIONS
    EVALUATOR_POSITIONS_FULL_PLUGIN="$<TARGET_FILE:interact2ar_evaluator_positions_full>"
    EVALUATOR_POSITIONS_BODY_PLUGIN="$<TARGET_FILE:interact2ar_evaluator_positions_body>"
    EVALUATOR_POSITIONS_HANDS_PLUGIN="$<TARGET_FILE:interact2ar_evaluator_positions_hands>"
    EVALUATOR_ROTATIONS_PLUGIN="$<TARGET_FILE:interact2ar_evaluator_rotations>")
add_dependencies(evaluator_plugin_tests interact2ar_plugins)

interact2ar_add_test(baseline_plugin_tests
  SOURCES plugins/baselines/retrieval_test.cc
  DEFINITIONS BASELINE_RETRIEVAL_PLUGIN="$<TARGET_FILE:interact2ar_baseline_retrieval>")
add_dependencies(baseline_plugin_tests interact2ar_plugins)
interact2ar_add_test(intermask_tests PER_TEST
  SOURCES plugins/baselines/intermask_test.cc
  LIBRARIES interact2ar_intermask
  DEFINITIONS PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}")
add_dependencies(intermask_tests interact2ar_plugins)
interact2ar_add_test(t2m_tests PER_TEST
  SOURCES plugins/baselines/t2m_test.cc
  LIBRARIES interact2ar_t2m
  DEFINITIONS PLUGIN_DIR="${INTERACT2AR_PLUGIN_OUTPUT_DIR}")
add_dependencies(t2m_tests interact2ar_plugins)

# Crash drills (scripts/crash_drill.sh): 3 kills at random moments here, 20 in the documented run.
add_test(NAME crash_drill COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/crash_drill.sh 3 ${CMAKE_BINARY_DIR})
set_tests_properties(crash_drill PROPERTIES ${INTERACT2AR_TEST_PROPERTIES})

# The twin's cross-attention, gathered per person, against the masked attention over all people.
add_test(NAME cross_attention_script
         COMMAND ${INTERACT2AR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/cross_attention_test.py
                 ${PROJECT_SOURCE_DIR}/scripts/pytorch_twin.py)
set_tests_properties(cross_attention_script PROPERTIES ${INTERACT2AR_TEST_PROPERTIES})

# The reproduction check's fingerprint and comparison (scripts/reproduction_check.py).
add_test(NAME reproduction_check_script
         COMMAND ${INTERACT2AR_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/reproduction_check_test.py
                 ${PROJECT_SOURCE_DIR}/scripts/reproduction_check.py)
