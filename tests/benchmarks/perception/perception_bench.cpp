// Perception benchmark: the head camera's render + detect rate, the pose error of products seen
// from random views, and the detection rate against distance and blur. One thread: llvmpipe (the
// OSMesa rasteriser) is told to use none of its own (LP_NUM_THREADS=0) unless --gl-threads says
// otherwise. Prints a table and, with --json FILE, the figures for run.py to compare builds.
//
// usage: perception_bench [--views 100] [--frames 200] [--seed 1] [--gl-threads 0] [--json FILE]
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reasoner/knowledge/store.h"
#include "simulator/perception/camera.h"
#include "simulator/perception/tags.h"
#include "simulator/world/scene.h"

using namespace restock;
using namespace restock::simulator;
using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

namespace {

double cpu_s() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

double wall_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double k = p * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(k);
  return i + 1 < v.size() ? v[i] + (k - i) * (v[i + 1] - v[i]) : v[i];
}

struct Bench {
  knowledge::World world;
  std::vector<world::ProductSpec> specs;
  std::unique_ptr<world::Scene> scene;
  SimTK::State state;
  perception::CameraInfo camera;

  bool set_up() {
    reasoner::Diagnostics diag;
    auto w = knowledge::load_world(RESTOCK_SOURCE_DIR "/rules/default_store/world.yaml", diag);
    auto c = perception::load_camera_info(perception::default_camera_info_file(), diag);
    if (!w || !c) {
      std::fprintf(stderr, "%s", diag.format_all().c_str());
      return false;
    }
    world = *w;
    camera = *c;
    // Four products on the stock table, one turned.
    const auto& stock = *world.table("stock_table");
    const double half = world.geometry.product_size_m / 2;
    const char* tags[] = {"april_tag_cube_15", "april_tag_cube_23", "april_tag_cube_24", "april_tag_cube_8"};
    for (int i = 0; i < 4; ++i)
      specs.push_back({tags[i], 0.5,
                       world::Scene::pose_ground_table_top(stock) *
                           Transform(Rotation(i == 2 ? 0.3 : 0.0, SimTK::ZAxis), Vec3(-0.05, -0.3 + 0.2 * i, half))});
    // The robot out of the way, behind the stock table's waypoint.
    scene = world::Scene::build(world, specs, diag);
    if (!scene) {
      std::fprintf(stderr, "%s", diag.format_all().c_str());
      return false;
    }
    state = scene->initial_state(specs);
    scene->system.realize(state, SimTK::Stage::Position);
    return true;
  }
  Vec3 truth(const std::string& tag) const { return scene->pose_ground_product(state, *scene->product(tag)).p(); }
  /// A camera `distance` from a product's centre, `elevation` above its horizontal, at `azimuth`
  /// on the robot's side of the table (within 60 degrees of the waypoint's direction).
  Transform view(const Vec3& target, double distance, double elevation, double azimuth) const {
    const Vec3 eye = target + distance * Vec3(-std::cos(elevation) * std::cos(azimuth),
                                              -std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    return perception::look_at(eye, target);
  }
};

}  // namespace

int main(int argc, char** argv) {
  int views = 100, frames = 200;
  unsigned seed = 1;
  std::string json_file, gl_threads = "0";
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--views")
      views = std::atoi(next().c_str());
    else if (a == "--frames")
      frames = std::atoi(next().c_str());
    else if (a == "--seed")
      seed = static_cast<unsigned>(std::atoi(next().c_str()));
    else if (a == "--gl-threads")
      gl_threads = next();
    else if (a == "--json")
      json_file = next();
    else {
      std::fprintf(stderr,
                   "usage: perception_bench [--views N] [--frames N] [--seed S] [--gl-threads N] [--json FILE]\n");
      return 2;
    }
  }
  setenv("LP_NUM_THREADS", gl_threads.c_str(), 1);  // before the first GL context
  Bench b;
  if (!b.set_up()) return 1;
  reasoner::Diagnostics diag;
  auto renderer = perception::Renderer::create(b.camera, diag);
  if (!renderer) {
    std::fprintf(stderr, "%s", diag.format_all().c_str());
    return 1;
  }
  perception::TagDetector detector(b.camera, perception::detector_options(b.world));
  nlohmann::json out;
  std::mt19937 rng(seed);

  // 1. Frames per second: the head camera's view of the stock table from its waypoint.
  {
    const Vec3 centre = world::Scene::pose_ground_table_top(*b.world.table("stock_table")) * Vec3(0, 0, 0.06);
    const Transform X = b.view(centre, 1.0, 0.7, 0.0);
    renderer->render(*b.scene, b.state, X);  // the first frame builds the textures
    double render_cpu = 0, detect_cpu = 0;
    const double w0 = wall_s();
    std::size_t found = 0;
    for (int i = 0; i < frames; ++i) {
      double c0 = cpu_s();
      cv::Mat image = renderer->render(*b.scene, b.state, X);
      double c1 = cpu_s();
      found += detector.detect(image, X).size();
      render_cpu += c1 - c0, detect_cpu += cpu_s() - c1;
    }
    const double wall = wall_s() - w0;
    out["fps"] = {{"frames", frames},
                  {"render_ms", 1e3 * render_cpu / frames},
                  {"detect_ms", 1e3 * detect_cpu / frames},
                  {"fps_cpu", frames / (render_cpu + detect_cpu)},
                  {"fps_wall", frames / wall},
                  {"tags_per_frame", double(found) / frames}};
    std::printf(
        "render + detect 640x480, %s GL threads: render %.2f ms, detect %.2f ms CPU per frame: %.1f fps "
        "(CPU), %.1f fps (wall), %.1f tags a frame\n",
        gl_threads.c_str(), 1e3 * render_cpu / frames, 1e3 * detect_cpu / frames, frames / (render_cpu + detect_cpu),
        frames / wall, double(found) / frames);
  }

  // 2. Pose error of a product over random views 0.5-2 m away (elevation 20-70 degrees).
  {
    std::uniform_real_distribution<double> d(0.5, 2.0), el(20 * SimTK::Pi / 180, 70 * SimTK::Pi / 180),
        az(-SimTK::Pi / 3, SimTK::Pi / 3);
    std::uniform_int_distribution<int> which(0, 3);
    std::map<std::string, std::vector<double>> by_bin;
    int seen = 0;
    for (int i = 0; i < views; ++i) {
      const std::string tag = b.specs[which(rng)].tag;
      const double dist = d(rng);
      const Transform X = b.view(b.truth(tag), dist, el(rng), az(rng));
      auto products = perception::products_seen(detector.detect(renderer->render(*b.scene, b.state, X), X));
      for (const auto& p : products) {
        if (p.tag != tag) continue;
        ++seen;
        const double error = (p.pose_ground_product.p() - b.truth(tag)).norm();
        const char* bin = dist < 1.0 ? "0.5-1.0" : dist < 1.25 ? "1.0-1.25" : dist < 1.75 ? "1.25-1.75" : "1.75-2.0";
        by_bin[bin].push_back(error);
        by_bin["all"].push_back(error);
      }
    }
    std::printf("pose error over %d random views 0.5-2 m (%d seen):\n  %-10s %6s %10s %10s %10s\n", views, seen,
                "distance", "views", "median mm", "p90 mm", "max mm");
    for (const char* bin : {"0.5-1.0", "1.0-1.25", "1.25-1.75", "1.75-2.0", "all"}) {
      const auto& e = by_bin[bin];
      out["pose_error"][bin] = {{"views", e.size()},
                                {"median_mm", 1e3 * percentile(e, 0.5)},
                                {"p90_mm", 1e3 * percentile(e, 0.9)},
                                {"max_mm", e.empty() ? NAN : 1e3 * *std::max_element(e.begin(), e.end())}};
      std::printf("  %-10s %6zu %10.2f %10.2f %10.2f\n", bin, e.size(), 1e3 * percentile(e, 0.5),
                  1e3 * percentile(e, 0.9), e.empty() ? NAN : 1e3 * *std::max_element(e.begin(), e.end()));
    }
    out["pose_error"]["seen"] = seen;
    out["pose_error"]["views"] = views;
  }

  // 3. Detection rate against distance and blur (the product in the middle of the image).
  {
    const std::vector<double> distances = {0.5, 1.0, 1.5, 2.0, 2.5, 3.0}, blurs = {0, 1, 2, 3};
    const int per_cell = std::max(5, views / 5);
    std::uniform_real_distribution<double> el(20 * SimTK::Pi / 180, 70 * SimTK::Pi / 180),
        az(-SimTK::Pi / 3, SimTK::Pi / 3);
    std::uniform_int_distribution<int> which(0, 3);
    std::printf("detection rate (%d views a cell), distance m x blur sigma px:\n  %-6s", per_cell, "m");
    for (double s : blurs) std::printf(" %7.0f px", s);
    std::printf("\n");
    for (double dist : distances) {
      std::printf("  %-6.1f", dist);
      for (double blur : blurs) {
        perception::RenderOptions options;
        options.blur_sigma_px = blur;
        options.noise_sigma = 2;
        options.seed = seed;
        auto r = perception::Renderer::create(b.camera, diag, options);
        int hits = 0;
        for (int i = 0; i < per_cell; ++i) {
          const std::string tag = b.specs[which(rng)].tag;
          const Transform X = b.view(b.truth(tag), dist, el(rng), az(rng));
          for (const auto& p : perception::products_seen(detector.detect(r->render(*b.scene, b.state, X), X)))
            hits += p.tag == tag;
        }
        const double rate = double(hits) / per_cell;
        char key[32];
        std::snprintf(key, sizeof key, "%.1f m, blur %.0f px", dist, blur);
        out["detection_rate"][key] = rate;
        std::printf(" %10.2f", rate);
      }
      std::printf("\n");
    }
  }
  if (!json_file.empty()) std::ofstream(json_file) << out.dump(2) << "\n";
  return 0;
}
