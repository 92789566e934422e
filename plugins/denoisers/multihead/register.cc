#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"
#include "multihead_denoiser.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::MultiHeadDenoiser>(
      "denoiser.multihead", "Interact2Ar's denoiser: a cooperative encoder feeding trajectory, body and hand heads"));
}
