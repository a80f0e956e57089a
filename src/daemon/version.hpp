// What build this is: the project's version (CMake's project(VERSION)) and the build it came
// from (the git commit, "-dirty" when the tree had changes, and the build type), for
// `hatchd --version`, the `status` object and /metrics. A site reports these with a problem.
#pragma once

namespace hatch::daemon {

const char* Version();  ///< e.g. "0.1.0"
const char* Build();    ///< e.g. "ff7a2ca1b2c3-dirty Release"

}  // namespace hatch::daemon
