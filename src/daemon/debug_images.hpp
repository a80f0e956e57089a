// Debug images of one cycle (as the paper's Figures 8–10): PM^x and PM^y with the
// candidate lines drawn over them (accepted green, rejected red, the chosen edges blue) and the
// P origin marked; both Hough accumulators as heat maps; the voxel cloud of G as a binary PLY.
#pragma once

#include "hatch/pipeline.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace hatch::daemon {

/// Writes `<prefix>_pmx.png`, `_pmy.png`, `_hough_x.png`, `_hough_y.png` and `_g.ply` into
/// `dir` (created if missing) from the pipeline's state after Finish(). Returns the files
/// written. Throws std::runtime_error naming a file that cannot be written.
std::vector<std::filesystem::path> WriteDebugImages(const HatchPipeline& pipeline,
                                                    const CycleResult& result,
                                                    const std::filesystem::path& dir,
                                                    const std::string& prefix);

}  // namespace hatch::daemon
