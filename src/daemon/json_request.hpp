// One request line of the JSON socket, parsed and validated without any I/O
// (tools/hatchctl/README.md "The protocol"). The server
// (json_server.cpp) hands every complete line here and either dispatches the request or sends
// the error reply this returns; keeping it pure lets the fuzzer drive it a million times a
// minute. Nothing here throws on the content of a line.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace hatch::daemon {

/// Requests are flat objects; anything nested deeper is refused before it is dumped anywhere
/// (dump() recurses, the parser does not).
inline constexpr int kMaxRequestDepth = 16;

/// The arguments of `set_platform`, validated (finite numbers) before the callback sees them.
struct PlatformUpdate {
    double x_m = 0.0;
    double y_m = 0.0;
    std::optional<double> z_m;      ///< absent: keep the current height
    std::optional<double> yaw_deg;  ///< absent: keep the current ψ_W
};

/// A line parsed into a request, or the error reply it gets.
struct ParsedRequest {
    bool ok = false;         ///< false: reply with error_code / error_message
    nlohmann::json id;       ///< echoed in the reply (a scalar, or null for none)
    std::string error_code;  ///< bad_utf8, rate_limited, bad_json, bad_request; empty when ok
    std::string error_message;
    nlohmann::json request;  ///< the request object (when ok)
    std::string cmd;         ///< its "cmd" (when ok)
};

/// The line without a trailing '\r' (CRLF line ends are fine), or nullopt when what is left is
/// blank (spaces and tabs only): a keep-alive, not a request.
std::optional<std::string_view> RequestText(std::string_view line);

/// Parses one request text (from RequestText). `allowed` says whether the client's rate limit
/// had a token for it: when not, the reply is `rate_limited` (still with the request's id when
/// it has one); `max_requests_per_s` only goes into that message. The checks run in this order:
/// UTF-8, JSON (depth at most kMaxRequestDepth), an object, a scalar "id", a string "cmd".
ParsedRequest ParseRequest(std::string_view text, bool allowed, double max_requests_per_s);

/// A finite number member, or nullopt when absent; when present with another type (or not
/// finite) nullopt too, and `error` says why (a later error replaces an earlier one).
std::optional<double> NumberMember(const nlohmann::json& request,
                                   const char* key,
                                   std::string& error);

/// A non-negative integer member (e.g. history's "n"), or nullopt when absent; `error` is set
/// on a wrong type or a negative value.
std::optional<uint64_t> CountMember(const nlohmann::json& request,
                                    const char* key,
                                    std::string& error);

/// The arguments of `set_platform`: "x_m" and "y_m" required, "z_m" and "yaw_deg" optional, all
/// finite numbers. False with `error` set when they are not.
bool ParsePlatformUpdate(const nlohmann::json& request, PlatformUpdate& out, std::string& error);

/// Well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF).
bool IsValidUtf8(std::string_view bytes);

}  // namespace hatch::daemon
