// A top-down map of the simulated store: tables, waypoints, robots and products coloured by the
// kind of table the rules send them to.
#pragma once

#include <map>
#include <string>

#include <Simbody.h>
#include <opencv2/core.hpp>

#include "simulator/world/scene.h"

namespace restock::simulator::report {

/// Writes an 8-bit BGR image as a PNG file.
bool write_png(const std::string& path, const cv::Mat& bgr);

/// Writes the map of `state` to a PNG file; `goal_kind` maps a product to its goal table's kind.
bool write_map_png(const std::string& path, const world::Scene& scene, const SimTK::State& state,
                   const std::map<std::string, std::string>& goal_kind, const std::string& caption);

}  // namespace restock::simulator::report
