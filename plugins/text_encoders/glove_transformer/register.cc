#include "glove_transformer.h"
#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::GloveTransformerEncoder>(
      "text_encoder.glove_transformer", "frozen GloVe vectors, a learned projection and a small transformer; tokens and a pooled vector"));
}
