// JSON pointer helpers (RFC 6901) used to name the location of every option in error messages.
#pragma once

#include <string>
#include <vector>

#include "interact2ar/export.h"

namespace interact2ar {

// Appends one reference token to a pointer, escaping '~' and '/': ("/a", "b/c") -> "/a/b~1c".
INTERACT2AR_API std::string pointer_append(const std::string& pointer, const std::string& key);
INTERACT2AR_API std::string pointer_append(const std::string& pointer, size_t index);

// The components of a dotted path ("a.b.c" -> a, b, c); ConfigError for an empty component.
INTERACT2AR_API std::vector<std::string> split_dotted(const std::string& dotted);

// Converts a dotted path as written on the command line ("generation.memory.short_frames")
// to a pointer ("/generation/memory/short_frames").
INTERACT2AR_API std::string dotted_to_pointer(const std::string& dotted);

// "/" for the document root, the pointer itself otherwise; for messages.
INTERACT2AR_API std::string pointer_or_root(const std::string& pointer);

}  // namespace interact2ar
