#include "hatch/m8/device_info.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>

namespace hatch::m8 {

namespace {

// A minimal element scanner: enough for the flat, known structure of deviceInfo (no CDATA,
// no entities in the fields we read). Tag names are compared without a namespace prefix.
struct Element {
    std::string_view attrs;  // text between the name and '>'
    std::string_view body;   // inner text, empty for <x/>
    std::size_t end = 0;     // offset just past the element in the searched text
};

bool NameMatches(std::string_view tag, std::string_view name) {
    const auto colon = tag.find(':');
    if (colon != std::string_view::npos) {
        tag = tag.substr(colon + 1);
    }
    return tag == name;
}

// The first element called `name` in text[from, …), or nullopt.
std::optional<Element> Find(std::string_view text, std::string_view name, std::size_t from = 0) {
    std::size_t pos = from;
    while (true) {
        const std::size_t lt = text.find('<', pos);
        if (lt == std::string_view::npos || lt + 1 >= text.size()) {
            return std::nullopt;
        }
        std::size_t i = lt + 1;
        if (text[i] == '/' || text[i] == '?' || text[i] == '!') {
            pos = i;
            continue;
        }
        std::size_t j = i;
        while (j < text.size() && text[j] != '>' && text[j] != '/' && text[j] != ' ' &&
               text[j] != '\t' && text[j] != '\r' && text[j] != '\n') {
            ++j;
        }
        const std::string_view tag = text.substr(i, j - i);
        const std::size_t gt = text.find('>', j);
        if (gt == std::string_view::npos) {
            return std::nullopt;
        }
        if (!NameMatches(tag, name)) {
            pos = gt;
            continue;
        }
        Element e;
        const bool self_closing = gt > 0 && text[gt - 1] == '/';
        e.attrs = text.substr(j, gt - j - (self_closing ? 1 : 0));
        if (self_closing) {
            e.end = gt + 1;
            return e;
        }
        // The matching close tag (the fields read here do not nest their own name).
        std::size_t k = gt + 1;
        while (true) {
            const std::size_t close = text.find("</", k);
            if (close == std::string_view::npos) {
                return std::nullopt;
            }
            const std::size_t cgt = text.find('>', close);
            if (cgt == std::string_view::npos) {
                return std::nullopt;
            }
            std::string_view ctag = text.substr(close + 2, cgt - close - 2);
            while (!ctag.empty() && (ctag.back() == ' ' || ctag.back() == '\t')) {
                ctag.remove_suffix(1);
            }
            if (NameMatches(ctag, name)) {
                e.body = text.substr(gt + 1, close - gt - 1);
                e.end = cgt + 1;
                return e;
            }
            k = cgt;
        }
    }
}

std::string_view Trim(std::string_view s) {
    while (!s.empty() &&
           (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n')) {
        s.remove_prefix(1);
    }
    while (!s.empty() &&
           (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n')) {
        s.remove_suffix(1);
    }
    return s;
}

std::optional<double> ToDouble(std::string_view s) {
    s = Trim(s);
    double v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) {
        return std::nullopt;
    }
    return v;
}

std::optional<int> ToInt(std::string_view s) {
    s = Trim(s);
    int v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
        return std::nullopt;
    }
    return v;
}

// Value of attribute `name` (quoted with ' or ") in an attribute string.
std::optional<std::string_view> Attr(std::string_view attrs, std::string_view name) {
    std::size_t pos = 0;
    while ((pos = attrs.find(name, pos)) != std::string_view::npos) {
        const bool starts = pos == 0 || attrs[pos - 1] == ' ' || attrs[pos - 1] == '\t' ||
                            attrs[pos - 1] == '\n' || attrs[pos - 1] == '\r';
        std::size_t i = pos + name.size();
        while (i < attrs.size() && attrs[i] == ' ')
            ++i;
        if (!starts || i >= attrs.size() || attrs[i] != '=') {
            pos += name.size();
            continue;
        }
        ++i;
        while (i < attrs.size() && attrs[i] == ' ')
            ++i;
        if (i >= attrs.size() || (attrs[i] != '"' && attrs[i] != '\'')) {
            return std::nullopt;
        }
        const char q = attrs[i];
        const std::size_t close = attrs.find(q, i + 1);
        if (close == std::string_view::npos) {
            return std::nullopt;
        }
        return attrs.substr(i + 1, close - i - 1);
    }
    return std::nullopt;
}

std::optional<std::array<double, kLasers>> ParseLasers(std::string_view calibration) {
    const auto lasers = Find(calibration, "lasers");
    if (!lasers) {
        return std::nullopt;
    }
    std::array<double, kLasers> v{};
    std::array<bool, kLasers> seen{};
    std::size_t pos = 0;
    while (const auto laser = Find(lasers->body, "laser", pos)) {
        pos = laser->end;
        // Plain locals rather than chained optionals (GCC 12 -Wmaybe-uninitialized).
        const auto id_text = Attr(laser->attrs, "id");
        const auto ve = Find(laser->body, "v");
        if (!id_text || !ve) {
            return std::nullopt;
        }
        const std::optional<int> id = ToInt(*id_text);
        const std::optional<double> value = ToDouble(ve->body);
        const int idv = id.value_or(-1);
        const double vv = value.value_or(std::numeric_limits<double>::infinity());
        if (idv < 0 || idv >= kLasers || !(std::abs(vv) <= std::numbers::pi / 2)) {
            return std::nullopt;
        }
        v[static_cast<std::size_t>(idv)] = vv;
        seen[static_cast<std::size_t>(idv)] = true;
    }
    for (bool s : seen) {
        if (!s) {
            return std::nullopt;
        }
    }
    return v;
}

}  // namespace

DeviceInfoResult ParseDeviceInfoXml(std::string_view xml) {
    DeviceInfoResult res;
    const auto root = Find(xml, "DeviceInfo");
    if (!root) {
        res.error = "deviceInfo: no DeviceInfo element";
        return res;
    }
    const auto model = Find(root->body, "model");
    if (!model || Trim(model->body).empty()) {
        res.error = "deviceInfo: DeviceInfo.model missing or empty";
        return res;
    }
    res.info.model = std::string(Trim(model->body));
    if (const auto cal = Find(root->body, "calibration")) {
        res.info.vertical_angles_rad = ParseLasers(cal->body);
        if (const auto enc = Find(cal->body, "encoder")) {
            if (const auto a = Find(enc->body, "amplitude")) {
                res.info.encoder_amplitude_rad = ToDouble(a->body);
            }
            if (const auto p = Find(enc->body, "phase")) {
                res.info.encoder_phase_rad = ToDouble(p->body);
            }
        }
    }
    if (const auto ticks = Find(root->body, "encoderTicks")) {
        const auto t = ToInt(ticks->body);
        if (t && *t > 0) {
            res.info.encoder_ticks = *t;
        }
    }
    res.ok = true;
    return res;
}

DeviceInfoResult ParseDeviceInfoHttp(std::string_view reply) {
    DeviceInfoResult res;
    const std::size_t eol = reply.find("\r\n");
    const std::string_view status = reply.substr(0, eol);
    if (status.substr(0, 5) != "HTTP/") {
        res.error = "deviceInfo: reply is not HTTP";
        return res;
    }
    const std::size_t sp = status.find(' ');
    if (sp == std::string_view::npos || status.substr(sp + 1, 3) != "200") {
        res.error = "deviceInfo: HTTP status is not 200: " + std::string(status);
        return res;
    }
    const std::size_t body = reply.find("\r\n\r\n");
    if (body == std::string_view::npos) {
        res.error = "deviceInfo: no end of HTTP headers";
        return res;
    }
    return ParseDeviceInfoXml(reply.substr(body + 4));
}

std::optional<std::array<double, kLasers>> VerticalAnglesFor(const DeviceInfo& info) {
    if (info.vertical_angles_rad) {
        return info.vertical_angles_rad;
    }
    if (info.model.rfind("M8", 0) == 0) {
        return kDefaultVerticalAnglesRad;
    }
    return std::nullopt;
}

}  // namespace hatch::m8
