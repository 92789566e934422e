#include "interact2ar/text/tokenizer.h"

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

}  // namespace interact2ar::text
