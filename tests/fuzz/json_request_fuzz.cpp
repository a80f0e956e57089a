// libFuzzer target for the JSON socket's request parsing (JSON request
// parsing and dispatch; tools/hatchctl/README.md). Every line of the input is parsed as a
// request (input format below). Checked on every line:
//   - nothing throws and nothing is read outside the line (ASan/UBSan watch);
//   - a request that parses has an object, a string "cmd" equal to the one returned and a
//     scalar id; one that does not has one of the documented error codes;
//   - IsValidUtf8 agrees with nlohmann's own strict UTF-8 check (two independent decoders);
//   - an accepted request dumped and parsed again is accepted again with the same cmd and id;
//   - the argument readers (history "n", subscribe "from_seq", set_platform) never throw and
//     only hand out finite numbers.
#include "json_request.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

namespace {

using hatch::daemon::ParsedRequest;
using nlohmann::json;

[[noreturn]] void Fail() {
    __builtin_trap();
}

bool KnownCode(const std::string& code) {
    return code == "bad_utf8" || code == "rate_limited" || code == "bad_json" ||
           code == "bad_request";
}

bool IsScalar(const json& j) {
    return j.is_null() || j.is_boolean() || j.is_number() || j.is_string();
}

/// nlohmann refuses to dump a string holding invalid UTF-8 with the strict handler.
bool StrictUtf8(std::string_view bytes) {
    try {
        (void)json(std::string(bytes)).dump();
        return true;
    } catch (const json::type_error&) {
        return false;
    }
}

void CheckArguments(const json& req) {
    std::string error;
    const auto n = hatch::daemon::CountMember(req, "n", error);
    if (n && !error.empty()) {
        Fail();
    }
    error.clear();
    (void)hatch::daemon::CountMember(req, "from_seq", error);
    error.clear();
    hatch::daemon::PlatformUpdate u;
    if (hatch::daemon::ParsePlatformUpdate(req, u, error)) {
        if (!error.empty() || !std::isfinite(u.x_m) || !std::isfinite(u.y_m) ||
            (u.z_m && !std::isfinite(*u.z_m)) || (u.yaw_deg && !std::isfinite(*u.yaw_deg))) {
            Fail();
        }
    } else if (error.empty()) {
        Fail();  // a refusal always says why
    }
}

void CheckLine(std::string_view line, bool allowed) {
    if (hatch::daemon::IsValidUtf8(line) != StrictUtf8(line)) {
        Fail();
    }
    const auto text = hatch::daemon::RequestText(line);
    if (!text) {
        return;
    }
    if (text->size() > line.size() || text->data() != line.data()) {
        Fail();  // a view into the line, never a copy elsewhere
    }
    const ParsedRequest r = hatch::daemon::ParseRequest(*text, allowed, 50.0);
    if (!IsScalar(r.id)) {
        Fail();
    }
    if (!r.ok) {
        if (!KnownCode(r.error_code) || r.error_message.empty() ||
            (!allowed && r.error_code != "rate_limited")) {
            Fail();
        }
        return;
    }
    if (!allowed || !r.request.is_object() || !r.request.contains("cmd") ||
        !r.request["cmd"].is_string() || r.request["cmd"].get<std::string>() != r.cmd) {
        Fail();
    }
    if (r.request.contains("id") ? r.request["id"] != r.id : !r.id.is_null()) {
        Fail();
    }
    CheckArguments(r.request);
    // What the server would send back is valid JSON that parses to an accepted request.
    // (Compared as text: an id of 1e400 parses to inf, which dumps as null.)
    const std::string again = r.request.dump();
    const ParsedRequest r2 = hatch::daemon::ParseRequest(again, true, 50.0);
    if (!r2.ok || r2.cmd != r.cmd || r2.id.dump() != r.id.dump()) {
        Fail();
    }
}

}  // namespace

// The same input format as json_server_fuzz, so both share tests/fuzz/json_corpus/:
// [flags][chunking seed][request stream]; flags bit 7 = the rate limit refused these lines.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    if (size < 2) {
        return 0;
    }
    const bool allowed = (data[0] & 0x80U) == 0;
    const std::string_view stream(reinterpret_cast<const char*>(data + 2), size - 2);
    try {
        std::size_t pos = 0;
        while (pos <= stream.size()) {
            const std::size_t nl = std::min(stream.find('\n', pos), stream.size());
            CheckLine(stream.substr(pos, nl - pos), allowed);
            pos = nl + 1;
        }
    } catch (...) {
        std::abort();  // nothing may escape on the data path
    }
    return 0;
}
