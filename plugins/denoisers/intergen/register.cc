#include "intergen_denoiser.h"
#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::InterGenDenoiser>(
      "denoiser.intergen", "InterGen's cooperative denoiser: weight-sharing person streams with cross-attention"));
}
