// JSON parsing for untrusted files (scenes, sweeps, plans): refuses duplicate keys in an object
// (RFC 8259 leaves their meaning open and nlohmann keeps the last one silently, so a repeated key
// would hide a typo) and nesting deeper than kMaxJsonDepth (copying or walking a document is
// recursive: a 400 KB file of nested lists would overflow the stack).
#pragma once

#include <cstddef>
#include <string>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtb/error.h"

namespace rtb {

// Far deeper than any scene, sweep or plan (they nest four levels), far below the stack's limit.
inline constexpr std::size_t kMaxJsonDepth = 128;

namespace detail {

// A first pass over the text as SAX events: linear in its size (nlohmann's callback parser, which
// this replaces, rescans the enclosing object or array at every object's end: quadratic in the
// number of objects), and it stops at the first duplicate key or the depth limit.
template <class Json>
class StrictJsonCheck : public nlohmann::json_sax<Json> {
 public:
  using Base = nlohmann::json_sax<Json>;
  explicit StrictJsonCheck(const std::string& where) : m_where(where) {}
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(typename Base::number_integer_t) override { return true; }
  bool number_unsigned(typename Base::number_unsigned_t) override { return true; }
  bool number_float(typename Base::number_float_t, const typename Base::string_t&) override { return true; }
  bool string(typename Base::string_t&) override { return true; }
  bool binary(typename Base::binary_t&) override { return true; }
  bool start_object(std::size_t) override {
    open(true);
    return true;
  }
  bool key(typename Base::string_t& k) override {
    if (!m_keys.back().insert(k).second) {
      std::string shown = k.substr(0, 64);
      for (char& c : shown)
        if (static_cast<unsigned char>(c) < 0x20) c = '?';
      throw Error(m_where + ": duplicate key '" + shown + "' in an object");
    }
    return true;
  }
  bool end_object() override {
    m_keys.pop_back();
    m_objects.pop_back();
    return true;
  }
  bool start_array(std::size_t) override {
    open(false);
    return true;
  }
  bool end_array() override {
    m_objects.pop_back();
    return true;
  }
  // Syntax errors: the second pass (json::parse) throws nlohmann's own exception for them.
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

 private:
  void open(bool object) {
    if (m_objects.size() >= kMaxJsonDepth)
      throw Error(m_where + ": nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    m_objects.push_back(object);
    if (object) m_keys.emplace_back();
  }
  const std::string& m_where;
  std::vector<bool> m_objects;                          // the open containers, innermost last (true: an object)
  std::vector<std::unordered_set<std::string>> m_keys;  // the keys of each open object
};

}  // namespace detail

// Parses `text`; a duplicate key or nesting beyond kMaxJsonDepth throws rtb::Error "WHERE: ..."
// (other syntax errors throw nlohmann's exceptions, as json::parse does).
template <class Json = nlohmann::json>
Json parseJsonStrict(const std::string& text, const std::string& where) {
  detail::StrictJsonCheck<Json> check(where);
  Json::sax_parse(text, &check);
  return Json::parse(text);  // also the syntax error the first pass stopped at, as nlohmann reports it
}

}  // namespace rtb
