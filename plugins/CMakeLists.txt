# Every plugin family has a folder; every plugin a folder of its own with its README.
add_custom_target(interact2ar_plugins)
add_subdirectory(memories)
add_subdirectory(denoisers)
add_subdirectory(text_encoders)
add_subdirectory(postprocess)
add_subdirectory(evaluators)
add_subdirectory(baselines)
