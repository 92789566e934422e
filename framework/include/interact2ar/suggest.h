// "Did you mean" suggestions for misspelled keys, ids and commands.
#pragma once

#include <string>
#include <vector>

#include "interact2ar/export.h"

namespace interact2ar {

// Optimal-string-alignment edit distance (insertions, deletions, substitutions and
// transpositions of adjacent characters each cost 1), case-insensitive.
INTERACT2AR_API int edit_distance(const std::string& a, const std::string& b);

// The candidates closest to `word`, best first, at most `max_results`, and only those close
// enough to be a plausible typo (distance <= max(2, |word| / 3)).
INTERACT2AR_API std::vector<std::string> nearest(const std::string& word,
                                                 const std::vector<std::string>& candidates,
                                                 size_t max_results = 3);

// " (did you mean 'a' or 'b'?)" or "" when nothing is close.
INTERACT2AR_API std::string did_you_mean(const std::string& word,
                                         const std::vector<std::string>& candidates);

}  // namespace interact2ar
