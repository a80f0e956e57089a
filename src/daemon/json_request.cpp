#include "json_request.hpp"

#include <cmath>

namespace hatch::daemon {

using nlohmann::json;

namespace {

bool IsScalar(const json& j) {
    return j.is_null() || j.is_boolean() || j.is_number() || j.is_string();
}

ParsedRequest Error(json id, const char* code, std::string message) {
    ParsedRequest r;
    r.id = std::move(id);
    r.error_code = code;
    r.error_message = std::move(message);
    return r;
}

}  // namespace

std::optional<std::string_view> RequestText(std::string_view line) {
    if (!line.empty() && line.back() == '\r') {
        line.remove_suffix(1);
    }
    if (line.find_first_not_of(" \t") == std::string_view::npos) {
        return std::nullopt;
    }
    return line;
}

ParsedRequest ParseRequest(std::string_view text, bool allowed, double max_requests_per_s) {
    // Invalid UTF-8 is refused before parsing: the id could not be echoed safely anyway.
    if (!IsValidUtf8(text)) {
        return allowed ? Error(json(), "bad_utf8", "request is not valid UTF-8")
                       : Error(json(), "rate_limited", "too many requests");
    }
    // nlohmann's parser takes a NUL byte for the end of its input, so `{"cmd":"status"}\0junk`
    // would pass as one request: a request is its JSON value and nothing after it (a raw NUL is
    // never part of a JSON text, not even inside a string).
    if (text.find('\0') != std::string_view::npos) {
        return allowed ? Error(json(), "bad_json", "bytes after the JSON value (a NUL byte)")
                       : Error(json(), "rate_limited", "too many requests");
    }
    bool too_deep = false;
    const json::parser_callback_t depth_guard = [&too_deep](int depth, json::parse_event_t, json&) {
        if (depth > kMaxRequestDepth) {
            too_deep = true;
            return false;
        }
        return true;
    };
    json req = json::parse(text.begin(), text.end(), depth_guard, false);
    // The id is taken before the other checks so that even a refused request is answered with
    // it (the reply echoes "id": tools/hatchctl/README.md "The protocol").
    json id;
    if (!too_deep && req.is_object()) {
        const auto it = req.find("id");
        if (it != req.end() && IsScalar(*it)) {
            id = *it;
        }
    }
    if (!allowed) {
        return Error(std::move(id), "rate_limited",
                     "too many requests: the limit is " + std::to_string(max_requests_per_s) +
                         " per second");
    }
    if (too_deep) {
        return Error(std::move(id), "bad_json",
                     "nested deeper than " + std::to_string(kMaxRequestDepth));
    }
    if (req.is_discarded()) {
        return Error(std::move(id), "bad_json",
                     "not one JSON text (malformed, or bytes after the JSON value)");
    }
    if (!req.is_object()) {
        return Error(std::move(id), "bad_request", "a request is a JSON object");
    }
    if (const auto it = req.find("id"); it != req.end() && !IsScalar(*it)) {
        return Error(std::move(id), "bad_request",
                     "\"id\" must be a string, number, boolean or null");
    }
    const auto cmd = req.find("cmd");
    if (cmd == req.end() || !cmd->is_string()) {
        return Error(std::move(id), "bad_request", "\"cmd\" (a string) is required");
    }
    ParsedRequest r;
    r.ok = true;
    r.id = std::move(id);
    r.cmd = cmd->get<std::string>();
    r.request = std::move(req);
    return r;
}

std::optional<double> NumberMember(const json& request, const char* key, std::string& error) {
    const auto it = request.find(key);
    if (it == request.end()) {
        return std::nullopt;
    }
    if (!it->is_number() || !std::isfinite(it->get<double>())) {
        error = std::string("\"") + key + "\" must be a finite number";
        return std::nullopt;
    }
    return it->get<double>();
}

std::optional<uint64_t> CountMember(const json& request, const char* key, std::string& error) {
    const auto it = request.find(key);
    if (it == request.end()) {
        return std::nullopt;
    }
    if (it->is_number_unsigned()) {
        return it->get<uint64_t>();
    }
    if (it->is_number_integer() && it->get<int64_t>() >= 0) {
        return static_cast<uint64_t>(it->get<int64_t>());
    }
    error = std::string("\"") + key + "\" must be a non-negative integer";
    return std::nullopt;
}

bool ParsePlatformUpdate(const json& request, PlatformUpdate& out, std::string& error) {
    const std::optional<double> x = NumberMember(request, "x_m", error);
    const std::optional<double> y = NumberMember(request, "y_m", error);
    out.z_m = NumberMember(request, "z_m", error);
    out.yaw_deg = NumberMember(request, "yaw_deg", error);
    if (error.empty() && (!x || !y)) {
        error = "\"x_m\" and \"y_m\" are required";
    }
    if (!error.empty()) {
        return false;
    }
    out.x_m = *x;
    out.y_m = *y;
    return true;
}

bool IsValidUtf8(std::string_view s) {
    std::size_t i = 0;
    while (i < s.size()) {
        const auto c = static_cast<unsigned char>(s[i]);
        if (c < 0x80) {
            ++i;
            continue;
        }
        std::size_t len = 0;
        uint32_t cp = 0;
        if (c >= 0xC2 && c <= 0xDF) {  // 0xC0, 0xC1 could only start overlong forms
            len = 2;
            cp = c & 0x1FU;
        } else if (c >= 0xE0 && c <= 0xEF) {
            len = 3;
            cp = c & 0x0FU;
        } else if (c >= 0xF0 && c <= 0xF4) {
            len = 4;
            cp = c & 0x07U;
        } else {
            return false;
        }
        if (s.size() - i < len) {
            return false;
        }
        for (std::size_t k = 1; k < len; ++k) {
            const auto b = static_cast<unsigned char>(s[i + k]);
            if ((b & 0xC0U) != 0x80U) {
                return false;
            }
            cp = (cp << 6) | (b & 0x3FU);
        }
        if (len == 3 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) {
            return false;
        }
        if (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) {
            return false;
        }
        i += len;
    }
    return true;
}

}  // namespace hatch::daemon
