// UTF-8 validity: JSON output (results, logs, the stream protocol) must be valid UTF-8, so text
// from outside (prompts, --set values, dataset captions) is checked where it enters.
#pragma once

#include <string>

#include "interact2ar/export.h"

namespace interact2ar {

// True when `text` is well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, at most
// U+10FFFF).
INTERACT2AR_API bool is_valid_utf8(const std::string& text);

}  // namespace interact2ar
