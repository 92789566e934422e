# The cooperative network code is compiled once, into a static library with a precompiled
# <torch/torch.h> (the header is expensive to compile in every file), which the other torch static
# libraries reuse; each plugin library is only its registration file linked against it. The GloVe
# text encoder (plugins/text_encoders/) uses its sinusoidal encodings too.
add_library(interact2ar_cooperative_denoisers STATIC
  cooperative/cooperative.cc
  intergen/intergen_denoiser.cc
  multihead/multihead_denoiser.cc)
set_target_properties(interact2ar_cooperative_denoisers PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(interact2ar_cooperative_denoisers PUBLIC interact2ar::core)
target_precompile_headers(interact2ar_cooperative_denoisers PRIVATE <torch/torch.h>)
interact2ar_project_warnings(interact2ar_cooperative_denoisers)

interact2ar_add_plugin(interact2ar_denoiser_intergen SOURCES intergen/register.cc LIBRARIES interact2ar_cooperative_denoisers)
interact2ar_add_plugin(interact2ar_denoiser_multihead SOURCES multihead/register.cc LIBRARIES interact2ar_cooperative_denoisers)
add_dependencies(interact2ar_plugins interact2ar_denoiser_intergen interact2ar_denoiser_multihead)
