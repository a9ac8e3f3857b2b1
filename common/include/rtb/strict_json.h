// JSON parsing that refuses duplicate keys in an object: RFC 8259 leaves their meaning open and
// nlohmann keeps the last one silently, so a repeated key in a scene or sweep file would hide a typo.
#pragma once

#include <string>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtb/error.h"

namespace rtb {

// Parses `text`; a duplicate key throws rtb::Error "WHERE: duplicate key 'K' in an object" (other
// syntax errors throw nlohmann's exceptions, as json::parse does).
template <class Json = nlohmann::json>
Json parseJsonStrict(const std::string& text, const std::string& where) {
  std::vector<std::unordered_set<std::string>> open;
  auto cb = [&](int, typename Json::parse_event_t event, Json& parsed) {
    using E = typename Json::parse_event_t;
    if (event == E::object_start) {
      open.emplace_back();
    } else if (event == E::object_end) {
      if (!open.empty()) open.pop_back();
    } else if (event == E::key && !open.empty()) {
      const std::string& k = parsed.template get_ref<const std::string&>();
      if (!open.back().insert(k).second) {
        std::string shown = k.substr(0, 64);
        for (char& c : shown)
          if (static_cast<unsigned char>(c) < 0x20) c = '?';
        throw Error(where + ": duplicate key '" + shown + "' in an object");
      }
    }
    return true;
  };
  return Json::parse(text, cb);
}

}  // namespace rtb
