#pragma once
// Number and name formatting shared by the Markdown report and the target checks (private to
// hatch-eval).
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "hatch/eval/eval.hpp"

namespace hatch::eval::detail {

/// Fixed decimals; "–" for no value. A value that rounds to zero prints as 0, never "-0.000".
inline std::string Fixed(std::optional<double> v, int decimals = 3) {
    if (!v) {
        return "–";
    }
    const double shown = std::abs(*v) < 0.5 * std::pow(10.0, -decimals) ? 0.0 : *v;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, shown);
    return buf;
}

/// Fixed decimals with an explicit sign ("+0.120"), for offsets and biases.
inline std::string Signed(double v, int decimals = 3) {
    const std::string s = Fixed(v, decimals);
    return s[0] == '-' || s == Fixed(0.0, decimals) ? s : "+" + s;
}

}  // namespace hatch::eval::detail
