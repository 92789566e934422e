# Text encoders (kind `text_encoder`): what a denoiser conditions on. A folder per plugin.
interact2ar_add_plugin(interact2ar_text_glove_transformer
  SOURCES glove_transformer/glove_transformer.cc glove_transformer/register.cc
  LIBRARIES interact2ar::text interact2ar_cooperative_denoisers)
add_dependencies(interact2ar_plugins interact2ar_text_glove_transformer)
