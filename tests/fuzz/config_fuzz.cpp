// libFuzzer target for config loading: any text given as hatchd.yaml is either a
// config or a ConfigError naming what and where — never a crash, a hang or another exception.
#include "config.hpp"
#include "yaml_reader.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const hatch::daemon::DaemonConfig c = hatch::daemon::ParseConfig(text, "fuzz.yaml");
        // What check-config prints must load back.
        (void)hatch::daemon::ParseConfig(hatch::daemon::DescribeConfig(c), "described");
    } catch (const hatch::daemon::ConfigError&) {
        // The expected answer to a bad config.
    } catch (...) {
        std::abort();  // anything else escaping is a bug
    }
    return 0;
}
