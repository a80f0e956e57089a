#include "json_commands.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <stdexcept>
#include <vector>

namespace hatch::daemon {

using nlohmann::json;

namespace {

/// The reply `head` with one more member whose value is already serialised JSON text (the
/// cycle lines of the history, so a cycle is dumped once however many clients ask for it).
JsonLine SpliceRaw(const json& head, std::string_view key, std::string_view raw_value) {
    auto s = std::make_shared<std::string>(DumpJson(head));
    s->pop_back();  // head is a non-empty object: its text ends in '}'
    *s += ",\"";
    *s += key;
    *s += "\":";
    *s += raw_value;
    *s += "}\n";
    return s;
}

std::string_view WithoutNewline(const std::string& line) {
    return std::string_view(line).substr(0, line.empty() ? 0 : line.size() - 1);
}

void AddId(json& reply, const json& id) {
    if (!id.is_null()) {
        reply["id"] = id;
    }
}

}  // namespace

std::string DumpJson(const json& j) {
    return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

JsonLine MakeJsonLine(const json& j) {
    auto s = std::make_shared<std::string>(DumpJson(j));
    s->push_back('\n');
    return s;
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
    // The loop runs over the longer length whatever the bytes are, so the time says nothing
    // about where the first difference is.
    const std::size_t n = std::max(a.size(), b.size());
    unsigned diff = a.size() == b.size() ? 0U : 1U;
    for (std::size_t i = 0; i < n; ++i) {
        const auto ca = i < a.size() ? static_cast<unsigned char>(a[i]) : 0U;
        const auto cb = i < b.size() ? static_cast<unsigned char>(b[i]) : 0U;
        diff |= ca ^ cb;
    }
    return diff == 0;
}

CommandDispatcher::CommandDispatcher(const ServerSection& config, JsonServerStats& stats)
    : config_(config), stats_(stats) {}

void CommandDispatcher::SetCommandHandler(const std::string& cmd,
                                          CommandHandler handler,
                                          bool control) {
    static const std::array<std::string_view, 9> kBuiltIn = {"latest",       "history", "subscribe",
                                                             "unsubscribe",  "status",  "scan",
                                                             "set_platform", "auth",    ""};
    if (std::find(kBuiltIn.begin(), kBuiltIn.end(), cmd) != kBuiltIn.end() || !handler) {
        throw std::invalid_argument("JsonServer: cannot register command \"" + cmd + "\"");
    }
    extra_handlers_[cmd] = Extra{std::move(handler), control};
}

JsonLine CommandDispatcher::Remember(const json& cycle) {
    uint64_t seq = have_seq_ ? last_seq_ + 1 : 0;
    const auto it = cycle.is_object() ? cycle.find("seq") : cycle.end();
    // Any non-negative integer: a seq set from a signed int is stored signed by nlohmann::json.
    if (it != cycle.end() && it->is_number_integer() &&
        (it->is_number_unsigned() || it->get<int64_t>() >= 0)) {
        seq = it->get<uint64_t>();
    }
    have_seq_ = true;
    last_seq_ = seq;
    ++stats_.published;
    JsonLine line = MakeJsonLine(cycle);
    if (config_.history_cycles > 0) {
        history_.push_back({seq, line});
        while (history_.size() > config_.history_cycles) {
            history_.pop_front();
        }
    }
    return line;
}

bool CommandDispatcher::TokenMatches(const json& req) const {
    const std::string& want = config_.control_token;
    const auto it = req.find("token");
    return !want.empty() && it != req.end() && it->is_string() &&
           ConstantTimeEquals(it->get_ref<const std::string&>(), want);
}

void CommandDispatcher::Dispatch(CommandPeer& peer,
                                 const std::string& cmd,
                                 const json& req,
                                 const json& id) {
    if (cmd == "latest") {
        Latest(peer, id);
    } else if (cmd == "history") {
        History(peer, req, id);
    } else if (cmd == "subscribe") {
        Subscribe(peer, req, id);
    } else if (cmd == "unsubscribe") {
        peer.SetSubscribed(false);
        ReplyOk(peer, id, json::object());
    } else if (cmd == "status") {
        Status(peer, id);
    } else if (cmd == "auth") {
        Auth(peer, id);
    } else if (cmd == "scan") {
        if (Authorised(peer, req, id)) {
            Control(peer, id, [&](ControlReply& out) {
                if (!scan_handler_) {
                    return false;
                }
                out = scan_handler_(req);
                return true;
            });
        }
    } else if (cmd == "set_platform") {
        if (Authorised(peer, req, id)) {
            SetPlatform(peer, req, id);
        }
    } else if (const auto extra = extra_handlers_.find(cmd); extra != extra_handlers_.end()) {
        if (!extra->second.control || Authorised(peer, req, id)) {
            const CommandHandler& handler = extra->second.handler;
            Control(peer, id, [&](ControlReply& out) {
                out = handler(req);
                return true;
            });
        }
    } else {
        ReplyError(peer, id, "unknown_cmd", "unknown cmd \"" + cmd + "\"");
    }
}

void CommandDispatcher::Latest(CommandPeer& peer, const json& id) const {
    json head = {{"ok", true}};
    AddId(head, id);
    if (history_.empty()) {
        head["cycle"] = nullptr;
        peer.Send(MakeJsonLine(head));
        return;
    }
    peer.Send(SpliceRaw(head, "cycle", WithoutNewline(*history_.back().line)));
}

void CommandDispatcher::History(CommandPeer& peer, const json& req, const json& id) const {
    std::string error;
    const std::optional<uint64_t> n = CountMember(req, "n", error);
    if (!error.empty()) {
        ReplyError(peer, id, "bad_request", error);
        return;
    }
    const std::size_t limit = std::min<std::size_t>(config_.history_cycles, history_.size());
    const std::size_t count = n ? static_cast<std::size_t>(std::min<uint64_t>(*n, limit)) : limit;
    std::string raw = "[";
    for (std::size_t i = history_.size() - count; i < history_.size(); ++i) {
        if (raw.size() > 1) {
            raw += ',';
        }
        raw += WithoutNewline(*history_[i].line);
    }
    raw += ']';
    json head = {{"ok", true}, {"count", count}};
    AddId(head, id);
    peer.Send(SpliceRaw(head, "cycles", raw));
}

void CommandDispatcher::Subscribe(CommandPeer& peer, const json& req, const json& id) const {
    std::string error;
    const std::optional<uint64_t> from = CountMember(req, "from_seq", error);
    if (!error.empty()) {
        ReplyError(peer, id, "bad_request", error);
        return;
    }
    peer.SetSubscribed(true);
    // What the history still holds from from_seq on, newest kept when the queue cannot take it
    // all, so the stream stays gap-free from "first_seq" on.
    std::vector<const Held*> replay;
    if (from) {
        for (const Held& held : history_) {
            if (held.seq >= *from) {
                replay.push_back(&held);
            }
        }
    }
    const std::size_t cap = config_.client_queue_lines;
    const std::size_t queued = peer.QueuedLines();
    const std::size_t room = cap > queued + 1 ? cap - queued - 1 : 0;
    if (replay.size() > room) {
        replay.erase(replay.begin(),
                     replay.begin() + static_cast<std::ptrdiff_t>(replay.size() - room));
    }
    json data = {{"subscribed", true}, {"replayed", replay.size()}};
    data["first_seq"] = replay.empty() ? json() : json(replay.front()->seq);
    ReplyOk(peer, id, data);
    for (const Held* held : replay) {
        peer.Send(held->line);
    }
}

void CommandDispatcher::Status(CommandPeer& peer, const json& id) const {
    json status = json::object();
    if (status_provider_) {
        try {
            json provided = status_provider_();
            if (provided.is_object()) {
                status = std::move(provided);
            } else {
                status["daemon"] = std::move(provided);
            }
        } catch (const std::exception& e) {
            ReplyError(peer, id, "internal", std::string("status provider failed: ") + e.what());
            return;
        } catch (...) {
            ReplyError(peer, id, "internal", "status provider failed");
            return;
        }
    }
    if (clients_) {
        status["clients"] = clients_();
    }
    ReplyOk(peer, id, {{"status", std::move(status)}});
}

void CommandDispatcher::Auth(CommandPeer& peer, const json& id) const {
    if (config_.control_token.empty()) {
        ReplyError(peer, id, "unavailable", "no server.control_token is configured");
    } else if (!peer.Authenticated()) {
        ReplyError(peer, id, "unauthorized", "\"auth\" needs the configured \"token\"");
    } else {
        ReplyOk(peer, id, {{"authenticated", true}});
    }
}

bool CommandDispatcher::Authorised(CommandPeer& peer, const json& req, const json& id) const {
    if (config_.control_token.empty()) {
        return true;
    }
    // A wrong token was refused (and logged) at the server's gate: here it is only absent.
    const bool ok = TokenMatches(req);
    if (!ok) {
        if (auth_failed_) {
            auth_failed_(peer.Address(), req.value("cmd", std::string("?")));
        }
        ReplyError(peer, id, "unauthorized", "control commands need the configured \"token\"");
    }
    return ok;
}

void CommandDispatcher::SetPlatform(CommandPeer& peer, const json& req, const json& id) const {
    std::string error;
    PlatformUpdate update;
    if (!ParsePlatformUpdate(req, update, error)) {
        ReplyError(peer, id, "bad_request", error);
        return;
    }
    Control(peer, id, [&](ControlReply& out) {
        if (!platform_handler_) {
            return false;
        }
        out = platform_handler_(update);
        return true;
    });
}

void CommandDispatcher::Control(CommandPeer& peer,
                                const json& id,
                                const std::function<bool(ControlReply&)>& call) const {
    ControlReply out;
    try {
        if (!call(out)) {
            ReplyError(peer, id, "unavailable", "this daemon does not take that command");
            return;
        }
    } catch (const std::exception& e) {
        ReplyError(peer, id, "internal", e.what());
        return;
    } catch (...) {
        ReplyError(peer, id, "internal", "the command's handler failed");
        return;
    }
    if (!out.ok) {
        ReplyError(peer, id, out.code.empty() ? "failed" : out.code, out.message);
        return;
    }
    ReplyOk(peer, id, out.data.is_object() ? out.data : json::object());
}

void CommandDispatcher::ReplyOk(CommandPeer& peer, const json& id, const json& data) const {
    json r = {{"ok", true}};
    AddId(r, id);
    for (const auto& [k, v] : data.items()) {
        if (k != "ok" && k != "id") {
            r[k] = v;
        }
    }
    peer.Send(MakeJsonLine(r));
}

void CommandDispatcher::ReplyError(CommandPeer& peer,
                                   const json& id,
                                   const std::string& code,
                                   const std::string& message) const {
    ++stats_.errors[code];
    json r = {{"ok", false}, {"error", {{"code", code}, {"message", message}}}};
    AddId(r, id);
    peer.Send(MakeJsonLine(r));
}

}  // namespace hatch::daemon
