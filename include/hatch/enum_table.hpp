// An enum's words (JSON, config, logs) as one table declared beside the enum, read both ways by
// the same lookups, so that each word is written once. Pure: no I/O.
//
//   enum class Light : uint8_t { kOff, kOn };
//   inline constexpr auto kLightNames =
//       std::to_array<EnumName<Light>>({{Light::kOff, "off"}, {Light::kOn, "on"}});
//   NameOf(kLightNames, Light::kOn)  // "on"
//   ValueOf(kLightNames, "off")      // Light::kOff
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace hatch {

/// One enumerator and its word. The word is a string literal, so a name handed on as a C
/// string stays valid and NUL-terminated.
template <typename E>
struct EnumName {
    E value;
    const char* name;
};

/// Every enumerator of E with its word, in the order messages list them. std::to_array sizes it
/// from the entries, so no entry can be left empty.
template <typename E, std::size_t N>
using EnumTable = std::array<EnumName<E>, N>;

/// The word of `value`; `fallback` for a value the table lacks (an integer cast to E that names
/// no enumerator), never undefined.
template <typename E, std::size_t N>
constexpr const char* NameOf(const EnumTable<E, N>& table, E value, const char* fallback = "?") {
    for (const EnumName<E>& entry : table) {
        if (entry.value == value) {
            return entry.name;
        }
    }
    return fallback;
}

/// The enumerator whose word is exactly `name` (case matters); nullopt for any other word.
template <typename E, std::size_t N>
constexpr std::optional<E> ValueOf(const EnumTable<E, N>& table, std::string_view name) {
    for (const EnumName<E>& entry : table) {
        if (name == entry.name) {
            return entry.value;
        }
    }
    return std::nullopt;
}

/// The words in table order, joined by `separator`: what an error message offers instead.
template <typename E, std::size_t N>
std::string NamesOf(const EnumTable<E, N>& table, std::string_view separator = ", ") {
    std::string out;
    for (std::size_t i = 0; i < N; ++i) {
        if (i > 0) {
            out += separator;
        }
        out += table[i].name;
    }
    return out;
}

}  // namespace hatch
