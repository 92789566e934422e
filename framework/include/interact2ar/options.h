// Strict reading of a component's JSON options.
//
// Every component (plugin, job, the experiment itself) reads its options through an
// OptionReader. The reader
//   - returns each option's value, or its documented default when absent;
//   - checks types and bounds, and on failure throws ConfigError naming the JSON pointer and
//     the bad value ("/generation/memory/stride: must be >= 1, got 0");
//   - remembers which keys were read, so finish() can reject every key nobody asked for, with a
//     "did you mean" hint (a misspelled key is never silently ignored);
//   - records the effective value of every option (resolved()) and its documentation
//     (documentation()), which the CLI prints with `interact2ar plugins show <id>`.
//
// Usage, in a component's Options::read():
//   OptionReader& r = ...;
//   options.stride = r.get<int64_t>("stride", 5, "every stride-th frame of the long part",
//                                   Bounds::at_least(1));
//   r.finish();
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar {

// Inclusive or exclusive numeric bounds; unbounded sides are empty.
struct INTERACT2AR_API Bounds {
  std::optional<double> min;
  std::optional<double> max;
  bool min_exclusive = false;
  bool max_exclusive = false;

  static Bounds none() { return {}; }
  static Bounds at_least(double v) { return {v, std::nullopt, false, false}; }
  static Bounds greater_than(double v) { return {v, std::nullopt, true, false}; }
  static Bounds in_range(double lo, double hi) { return {lo, hi, false, false}; }

  // Empty when `value` satisfies the bounds, else the reason ("must be >= 1").
  std::string violation(double value) const;
  // "", ">= 1", "in [0, 1]", ... for documentation.
  std::string describe() const;
};

class INTERACT2AR_API OptionReader {
 public:
  // `options` must be a JSON object (or null, read as {}). `pointer` locates it in its file;
  // `owner` (a plugin id or section name) is added to error messages. Keys listed in `ignored`
  // are neither read nor reported unknown (the "type" key a factory already consumed).
  OptionReader(nlohmann::json options, std::string pointer, std::string owner = "",
               std::vector<std::string> ignored = {"type"});

  // The value at `key`, or `default_value` when the key is absent. T is one of bool, int,
  // int64_t, double, std::string, std::vector<int64_t>, std::vector<double>,
  // std::vector<std::string>. Numbers are checked against `bounds` (each element for vectors).
  template <class T>
  T get(const std::string& key, const T& default_value, const std::string& doc,
        const Bounds& bounds = Bounds::none());

  // Like get(), but a missing key is an error.
  template <class T>
  T require(const std::string& key, const std::string& doc, const Bounds& bounds = Bounds::none());

  // A string that must be one of `choices`.
  std::string choice(const std::string& key, const std::string& default_value,
                     const std::vector<std::string>& choices, const std::string& doc);

  // A nested JSON value handed on unparsed to another component (a sub-object with its own
  // "type"); the resolved value is whatever the nested component reports back via
  // set_resolved().
  nlohmann::json raw(const std::string& key, const nlohmann::json& default_value,
                     const std::string& doc);
  // Replaces the recorded resolved value of an already read key.
  void set_resolved(const std::string& key, nlohmann::json value);

  bool has(const std::string& key) const;
  const std::string& pointer() const { return pointer_; }
  const std::string& owner() const { return owner_; }
  std::string pointer_of(const std::string& key) const;

  // Documentation mode (`interact2ar plugins show`): require() records its option and returns a
  // value-initialised T instead of failing, so every option of a component can be listed.
  void set_documenting(bool documenting) { documenting_ = documenting; }
  bool documenting() const { return documenting_; }

  // Throws ConfigError for the first key that was never read.
  void finish() const;

  // Every option read so far with its effective value.
  const nlohmann::json& resolved() const { return resolved_; }
  // {key: {"default": ..., "type": ..., "doc": ..., "bounds": ...}} for every option read so far.
  const nlohmann::json& documentation() const { return documentation_; }

  // A ConfigError for `key` carrying this reader's pointer and owner.
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;

 private:
  template <class T>
  T convert(const std::string& key, const nlohmann::json& value, const Bounds& bounds) const;
  void record(const std::string& key, const nlohmann::json& value, const nlohmann::json& def,
              const char* type, const std::string& doc, const Bounds& bounds, bool required);

  nlohmann::json options_;
  std::string pointer_;
  std::string owner_;
  std::vector<std::string> ignored_;
  std::vector<std::string> read_keys_;
  bool documenting_ = false;
  nlohmann::json resolved_ = nlohmann::json::object();
  nlohmann::json documentation_ = nlohmann::json::object();
};

// One-line rendering of a JSON value for messages, shortened when long.
INTERACT2AR_API std::string json_excerpt(const nlohmann::json& value, size_t max_chars = 60);

}  // namespace interact2ar
