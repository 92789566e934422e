#include "interact2ar/text/tokenizer.h"

#include <ATen/ATen.h>

#include <cctype>

namespace interact2ar::text {

namespace {

bool is_punct(char c) {
  switch (c) {
    case '.': case ',': case ';': case ':': case '!': case '?': case '(': case ')': case '[': case ']':
    case '{': case '}': case '"': case '/': case '&': case '*': case '+': case '=': case '<': case '>':
    case '`': case '~': case '#': case '%': case '$': case '@': case '^': case '|': case '\\':
      return true;
    default:
      return false;
  }
}

bool ends_with(const std::string& s, const char* suffix) {
  const size_t n = std::char_traits<char>::length(suffix);
  return s.size() > n && s.compare(s.size() - n, n, suffix) == 0;
}

// The package's vocabulary has no tokens with apostrophes (GloVe's "n't", "'s" are gone), so
// contractions are written out as the words they stand for; the possessive "'s" is dropped.
void push_word(std::string w, const GloveVectors* vocabulary, std::vector<std::string>& out) {
  while (!w.empty() && w.front() == '\'') w.erase(0, 1);
  std::vector<std::string> suffix;
  if (w == "can't" || w == "won't" || w == "shan't") {
    out.push_back(w == "can't" ? "can" : w == "won't" ? "will" : "shall");
    out.emplace_back("not");
    return;
  }
  if (ends_with(w, "n't")) {
    w.resize(w.size() - 3);
    suffix.emplace_back("not");
  } else {
    const std::pair<const char*, const char*> expansions[] = {{"'re", "are"}, {"'ll", "will"}, {"'ve", "have"},
                                                              {"'m", "am"}, {"'d", "would"}, {"'s", ""}};
    for (const auto& [ending, word] : expansions) {
      if (ends_with(w, ending)) {
        w.resize(w.size() - std::char_traits<char>::length(ending));
        if (*word != '\0') suffix.emplace_back(word);
        break;
      }
    }
  }
  while (!w.empty() && w.back() == '\'') w.pop_back();
  if (!w.empty()) {
    const bool hyphenated = w.find('-') != std::string::npos;
    if (hyphenated && vocabulary != nullptr && vocabulary->find(w) < 0) {
      std::string part;
      for (char c : w + "-") {
        if (c == '-') {
          if (!part.empty()) out.push_back(part);
          part.clear();
        } else {
          part += c;
        }
      }
    } else {
      out.push_back(w);
    }
  }
  out.insert(out.end(), suffix.begin(), suffix.end());
}

}  // namespace

std::set<std::string> word_set(const std::string& text) {
  const std::vector<std::string> tokens = tokenize(text);
  return {tokens.begin(), tokens.end()};
}

double word_overlap(const std::set<std::string>& a, const std::set<std::string>& b) {
  if (a.empty() && b.empty()) return 0.0;
  size_t common = 0;
  for (const auto& w : a) common += b.count(w);
  return static_cast<double>(common) / static_cast<double>(a.size() + b.size() - common);
}

std::vector<std::string> tokenize(const std::string& text, const GloveVectors* vocabulary) {
  std::vector<std::string> out;
  std::string word;
  auto flush = [&] {
    if (!word.empty()) push_word(word, vocabulary, out);
    word.clear();
  };
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(text[i])));
    if (std::isspace(static_cast<unsigned char>(c))) {
      flush();
    } else if (is_punct(c)) {
      // A point or comma between digits belongs to the number (3.5, 10,000).
      const bool in_number = (c == '.' || c == ',') && !word.empty() && std::isdigit(static_cast<unsigned char>(word.back())) &&
                             i + 1 < text.size() && std::isdigit(static_cast<unsigned char>(text[i + 1]));
      if (in_number) {
        word += c;
      } else {
        flush();
        out.emplace_back(1, c);
      }
    } else {
      word += c;
    }
  }
  flush();
  return out;
}

EncodedText encode(const std::string& text, const GloveVectors& vocabulary, int64_t max_tokens) {
  EncodedText e;
  e.tokens = tokenize(text, &vocabulary);
  if (max_tokens >= 0 && static_cast<int64_t>(e.tokens.size()) > max_tokens) e.tokens.resize(static_cast<size_t>(max_tokens));
  for (const std::string& t : e.tokens) {
    int64_t id = vocabulary.find(t);
    // The package dropped single letters: "a", the commonest word of motion descriptions,
    // takes the vector of its other form.
    if (id < 0 && t == "a") id = vocabulary.find("an");
    e.ids.push_back(id >= 0 ? id : unknown_id(vocabulary));
    if (id < 0) ++e.unknown;
  }
  return e;
}

TokenBatch encode_batch(const std::vector<std::string>& texts, const GloveVectors& vocabulary, int64_t max_tokens) {
  const auto B = static_cast<int64_t>(texts.size());
  std::vector<EncodedText> encoded;
  int64_t L = 1;
  for (const std::string& t : texts) {
    encoded.push_back(encode(t, vocabulary, max_tokens));
    L = std::max<int64_t>(L, static_cast<int64_t>(encoded.back().ids.size()));
  }
  TokenBatch out{at::full({B, L}, unknown_id(vocabulary), at::kLong), at::ones({B}, at::kLong)};
  auto ids = out.ids.accessor<int64_t, 2>();
  auto lengths = out.lengths.accessor<int64_t, 1>();
  for (int64_t b = 0; b < B; ++b) {
    const auto& e = encoded[static_cast<size_t>(b)].ids;
    for (size_t i = 0; i < e.size(); ++i) ids[b][static_cast<int64_t>(i)] = e[i];
    lengths[b] = std::max<int64_t>(1, static_cast<int64_t>(e.size()));
  }
  return out;
}

at::Tensor lookup_word_vectors(const at::Tensor& table, const at::Tensor& unknown, const at::Tensor& ids, int64_t unknown_id) {
  const at::Tensor known = ids != unknown_id;
  const at::Tensor words = table.index_select(0, at::where(known, ids, at::zeros_like(ids)).flatten()).view({ids.size(0), ids.size(1), -1});
  return at::where(known.unsqueeze(-1), words, unknown.view({1, 1, -1}).expand_as(words));
}

}  // namespace interact2ar::text
