# libinteract2ar_framework.so: the stable core every plugin and the CLI link against.
add_library(interact2ar_framework SHARED
  src/baseline.cc
  src/component.cc
  src/denoiser.cc
  src/diffusion/diffusion.cc
  src/diffusion/losses.cc
  src/errors.cc
  src/evaluation/metrics.cc
  src/autoregressive.cc
  src/experiment.cc
  src/experiment_runner.cc
  src/files.cc
  src/generation.cc
  src/json_pointer.cc
  src/logging.cc
  src/memory_plot.cc
  src/memory_strategy.cc
  src/options.cc
  src/plugin_registry.cc
  src/postprocess.cc
  src/progress.cc
  src/render/line_plot.cc
  src/render/stick_figure.cc
  src/synth/actions.cc
  src/synth/choreography.cc
  src/synth/gait.cc
  src/synth/plausibility.cc
  src/synth/dataset.cc
  src/synth/gesture.cc
  src/synth/hand_shapes.cc
  src/synth/rig.cc
  src/text/contrastive_pretraining.cc
  src/text/glove.cc
  src/text/tokenizer.cc
  src/seed.cc
  src/suggest.cc
  src/threads.cc
  src/autocast.cc
  src/jobs/memory_report.cc
  src/jobs/train.cc
  src/jobs/train_evaluator.cc
  src/jobs/evaluate.cc
  src/jobs/quickstart.cc
  src/data/interx.cc
  src/io/npy.cc
  src/motion/bvh.cc
  src/motion/exporters.cc
  src/motion/ground_frame.cc
  src/motion/kinematics.cc
  src/motion/motion_file.cc
  src/motion/quality.cc
  src/motion/representation.cc
  src/motion/rotations.cc
  src/motion/skeleton.cc
)
add_library(interact2ar::framework ALIAS interact2ar_framework)
target_include_directories(interact2ar_framework PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(interact2ar_framework
  PUBLIC ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json
  PRIVATE TBB::tbb Boost::filesystem PkgConfig::CAIRO PkgConfig::LIBZIP ${CMAKE_DL_LIBS})
# Boost.DLL is header-only in 1.74 and uses Boost.Filesystem paths.
target_compile_definitions(interact2ar_framework PRIVATE
  INTERACT2AR_SOURCE_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

# Data files the toolkit reads at run time (skeleton, action names): <build>/share/interact2ar/.
set(INTERACT2AR_DATA_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/data/smplx_neutral_skeleton.json
  ${CMAKE_CURRENT_SOURCE_DIR}/data/interx_actions.json)
add_custom_target(interact2ar_data ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/share/interact2ar
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${INTERACT2AR_DATA_FILES} ${CMAKE_BINARY_DIR}/share/interact2ar/
  DEPENDS ${INTERACT2AR_DATA_FILES}
  COMMENT "Copying data files")
add_dependencies(interact2ar_framework interact2ar_data)
# Only what nearly every file includes: a PCH of ATen costs more to load than most files save.
target_precompile_headers(interact2ar_framework PRIVATE <nlohmann/json.hpp> <string> <vector> <map> <filesystem>)
interact2ar_project_warnings(interact2ar_framework)

find_package(benchmark REQUIRED)
add_executable(interact2ar
  cli/bench_command.cc
  cli/bench_denoiser.cc
  cli/data_command.cc
  cli/export_command.cc
  cli/refine_command.cc
  cli/metrics_command.cc
  cli/stream_command.cc
  cli/generate_command.cc
  cli/render_command.cc
  cli/main.cc
  cli/new_plugin_command.cc
  cli/memory_command.cc
  cli/plugins_command.cc
  cli/run_command.cc
  cli/text_command.cc
)
target_link_libraries(interact2ar PRIVATE ${INTERACT2AR_MALLOC_LIBS} interact2ar::framework Boost::program_options benchmark::benchmark TBB::tbb)
target_compile_definitions(interact2ar PRIVATE INTERACT2AR_VERSION="${PROJECT_VERSION}")
target_precompile_headers(interact2ar PRIVATE <nlohmann/json.hpp> <boost/program_options.hpp>)
interact2ar_project_warnings(interact2ar)
# The plugins are loaded at run time, never linked: build them whenever the CLI is built.
add_dependencies(interact2ar interact2ar_plugins)
