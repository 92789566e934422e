#include "interact2ar/options.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/json_pointer.h"
#include "interact2ar/suggest.h"

namespace interact2ar {

namespace {

std::string number_text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

template <class T> struct TypeName;
template <> struct TypeName<bool> { static constexpr const char* value = "boolean"; };
template <> struct TypeName<int> { static constexpr const char* value = "integer"; };
template <> struct TypeName<int64_t> { static constexpr const char* value = "integer"; };
template <> struct TypeName<double> { static constexpr const char* value = "number"; };
template <> struct TypeName<std::string> { static constexpr const char* value = "string"; };
template <> struct TypeName<std::vector<int64_t>> { static constexpr const char* value = "array of integers"; };
template <> struct TypeName<std::vector<double>> { static constexpr const char* value = "array of numbers"; };
template <> struct TypeName<std::vector<std::string>> { static constexpr const char* value = "array of strings"; };

}  // namespace

std::string json_excerpt(const nlohmann::json& value, size_t max_chars) {
  // An error message must not throw: bytes that are not UTF-8 become U+FFFD.
  std::string text = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (text.size() > max_chars) text = text.substr(0, max_chars - 3) + "...";
  return text;
}

std::string Bounds::violation(double value) const {
  if (std::isnan(value)) return "must be a finite number";
  if (min && (min_exclusive ? !(value > *min) : !(value >= *min))) {
    return std::string("must be ") + (min_exclusive ? "> " : ">= ") + number_text(*min);
  }
  if (max && (max_exclusive ? !(value < *max) : !(value <= *max))) {
    return std::string("must be ") + (max_exclusive ? "< " : "<= ") + number_text(*max);
  }
  return "";
}

std::string Bounds::describe() const {
  if (min && max) {
    return std::string(min_exclusive ? "(" : "[") + number_text(*min) + ", " + number_text(*max) +
           (max_exclusive ? ")" : "]");
  }
  if (min) return std::string(min_exclusive ? "> " : ">= ") + number_text(*min);
  if (max) return std::string(max_exclusive ? "< " : "<= ") + number_text(*max);
  return "";
}

OptionReader::OptionReader(nlohmann::json options, std::string pointer, std::string owner,
                           std::vector<std::string> ignored)
    : options_(std::move(options)),
      pointer_(std::move(pointer)),
      owner_(std::move(owner)),
      ignored_(std::move(ignored)) {
  if (options_.is_null()) options_ = nlohmann::json::object();
  if (!options_.is_object()) {
    ConfigError e("expected an object, got " + json_excerpt(options_), pointer_or_root(pointer_));
    if (!owner_.empty() && owner_.find('.') != std::string::npos) e.set_plugin_id(owner_);
    throw e;
  }
}

std::string OptionReader::pointer_of(const std::string& key) const {
  return pointer_append(pointer_, key);
}

void OptionReader::fail(const std::string& key, const std::string& message) const {
  ConfigError e(message, key.empty() ? pointer_or_root(pointer_) : pointer_of(key));
  // Plugin ids contain a dot; section names ("generation") do not and add nothing to a message
  // that already carries the pointer.
  if (owner_.find('.') != std::string::npos) e.set_plugin_id(owner_);
  throw e;
}

bool OptionReader::has(const std::string& key) const { return options_.contains(key); }

void OptionReader::record(const std::string& key, const nlohmann::json& value,
                          const nlohmann::json& def, const char* type, const std::string& doc,
                          const Bounds& bounds, bool required) {
  if (std::find(read_keys_.begin(), read_keys_.end(), key) == read_keys_.end()) {
    read_keys_.push_back(key);
  }
  resolved_[key] = value;
  nlohmann::json d = {{"type", type}, {"doc", doc}};
  if (required) d["required"] = true;
  else d["default"] = def;
  const std::string b = bounds.describe();
  if (!b.empty()) d["bounds"] = b;
  documentation_[key] = std::move(d);
}

template <class T>
T OptionReader::convert(const std::string& key, const nlohmann::json& value,
                        const Bounds& bounds) const {
  auto type_error = [&]() {
    fail(key, std::string("expected ") + TypeName<T>::value + ", got " + json_excerpt(value));
  };
  auto check_number = [&](double v, const std::string& shown) {
    const std::string why = bounds.violation(v);
    if (!why.empty()) fail(key, why + ", got " + shown);
  };
  if constexpr (std::is_same_v<T, bool>) {
    if (!value.is_boolean()) type_error();
    return value.get<bool>();
  } else if constexpr (std::is_same_v<T, int> || std::is_same_v<T, int64_t>) {
    if (!value.is_number_integer()) type_error();
    if (value.is_number_unsigned() &&
        value.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<T>::max())) {
      fail(key, "integer out of range, got " + value.dump());
    }
    const int64_t v = value.get<int64_t>();
    if (v < std::numeric_limits<T>::min() || v > std::numeric_limits<T>::max()) {
      fail(key, "integer out of range, got " + value.dump());
    }
    check_number(static_cast<double>(v), value.dump());
    return static_cast<T>(v);
  } else if constexpr (std::is_same_v<T, double>) {
    if (!value.is_number()) type_error();
    const double v = value.get<double>();
    check_number(v, value.dump());
    return v;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!value.is_string()) type_error();
    return value.get<std::string>();
  } else {
    using Element = typename T::value_type;
    if (!value.is_array()) type_error();
    T out;
    for (size_t i = 0; i < value.size(); ++i) {
      const nlohmann::json& e = value[i];
      // Element errors point at the element: "/sizes/2".
      auto element_error = [&](const std::string& message) {
        ConfigError error(message, pointer_append(pointer_of(key), i));
        if (owner_.find('.') != std::string::npos) error.set_plugin_id(owner_);
        throw error;
      };
      if constexpr (std::is_same_v<Element, std::string>) {
        if (!e.is_string()) element_error("expected string, got " + json_excerpt(e));
        out.push_back(e.get<std::string>());
      } else {
        constexpr bool is_real = std::is_same_v<Element, double>;
        if (!(is_real ? e.is_number() : e.is_number_integer())) {
          element_error(std::string("expected ") + (is_real ? "number" : "integer") + ", got " + json_excerpt(e));
        }
        const Element v = e.get<Element>();
        const std::string why = bounds.violation(static_cast<double>(v));
        if (!why.empty()) element_error(why + ", got " + e.dump());
        out.push_back(v);
      }
    }
    return out;
  }
}

template <class T>
T OptionReader::get(const std::string& key, const T& default_value, const std::string& doc,
                    const Bounds& bounds) {
  const nlohmann::json def = default_value;
  if (!options_.contains(key)) {
    record(key, def, def, TypeName<T>::value, doc, bounds, false);
    return default_value;
  }
  T value = convert<T>(key, options_.at(key), bounds);
  record(key, nlohmann::json(value), def, TypeName<T>::value, doc, bounds, false);
  return value;
}

template <class T>
T OptionReader::require(const std::string& key, const std::string& doc, const Bounds& bounds) {
  if (!options_.contains(key)) {
    if (documenting_) {
      record(key, nullptr, nullptr, TypeName<T>::value, doc, bounds, true);
      return T{};
    }
    fail(key, std::string("required ") + TypeName<T>::value + " is missing");
  }
  T value = convert<T>(key, options_.at(key), bounds);
  record(key, nlohmann::json(value), nullptr, TypeName<T>::value, doc, bounds, true);
  return value;
}

std::string OptionReader::choice(const std::string& key, const std::string& default_value,
                                 const std::vector<std::string>& choices, const std::string& doc) {
  std::string value = get<std::string>(key, default_value, doc);
  if (std::find(choices.begin(), choices.end(), value) == choices.end()) {
    std::string list;
    for (const std::string& c : choices) list += (list.empty() ? "" : ", ") + c;
    fail(key, "'" + value + "' is not one of " + list + did_you_mean(value, choices));
  }
  documentation_[key]["choices"] = choices;
  return value;
}

nlohmann::json OptionReader::raw(const std::string& key, const nlohmann::json& default_value,
                                 const std::string& doc) {
  nlohmann::json value = options_.contains(key) ? options_.at(key) : default_value;
  record(key, value, default_value, "object", doc, Bounds::none(), false);
  return value;
}

void OptionReader::set_resolved(const std::string& key, nlohmann::json value) {
  resolved_[key] = std::move(value);
}

void OptionReader::finish() const {
  for (auto it = options_.begin(); it != options_.end(); ++it) {
    const std::string& key = it.key();
    if (std::find(read_keys_.begin(), read_keys_.end(), key) != read_keys_.end()) continue;
    if (std::find(ignored_.begin(), ignored_.end(), key) != ignored_.end()) continue;
    std::string known;
    for (const std::string& k : read_keys_) known += (known.empty() ? "" : ", ") + k;
    fail(key, "unknown key '" + key + "'" + did_you_mean(key, read_keys_) +
                  (known.empty() ? "; this object takes no options" : "; known keys: " + known));
  }
}

#define INTERACT2AR_INSTANTIATE(T)                                                          \
  template INTERACT2AR_API T OptionReader::get<T>(const std::string&, const T&,             \
                                                  const std::string&, const Bounds&);       \
  template INTERACT2AR_API T OptionReader::require<T>(const std::string&, const std::string&, \
                                                      const Bounds&);
INTERACT2AR_INSTANTIATE(bool)
INTERACT2AR_INSTANTIATE(int)
INTERACT2AR_INSTANTIATE(int64_t)
INTERACT2AR_INSTANTIATE(double)
INTERACT2AR_INSTANTIATE(std::string)
INTERACT2AR_INSTANTIATE(std::vector<int64_t>)
INTERACT2AR_INSTANTIATE(std::vector<double>)
INTERACT2AR_INSTANTIATE(std::vector<std::string>)
#undef INTERACT2AR_INSTANTIATE

}  // namespace interact2ar
