// What the config tests ask of a text: the ConfigError it is refused with ("" when it loads).
#pragma once

#include "config.hpp"
#include "yaml_reader.hpp"

#include <string>

namespace hatch::test {

/// The message ParseConfig refuses `text` with, the file named "test.yaml"; "" when it loads.
inline std::string ConfigErrorOf(const std::string& text) {
    try {
        (void)daemon::ParseConfig(text, "test.yaml");
    } catch (const daemon::ConfigError& e) {
        return e.what();
    }
    return "";
}

}  // namespace hatch::test
