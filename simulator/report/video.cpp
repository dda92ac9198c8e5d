#include "simulator/report/video.h"

#include <dlfcn.h>

#include <cstdlib>

namespace restock::simulator::report {

struct VideoWriter::Plugin {
  void* (*open)(const char*, double, int, int) = nullptr;
  int (*write)(void*, const unsigned char*, int, int, std::size_t) = nullptr;
  void (*close)(void*) = nullptr;
};

namespace {

const VideoWriter::Plugin* load_plugin(std::string& error) {
  static VideoWriter::Plugin plugin;
  static std::string failure;
  static bool tried = false;
  if (!tried) {
    tried = true;
    const char* env = std::getenv("RESTOCK_VIDEO_PLUGIN");
    const std::string file = env && *env ? env : RESTOCK_VIDEO_PLUGIN;
    void* lib = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      const char* why = dlerror();
      failure = "cannot load the video plugin '" + file + "': " + (why ? why : "unknown error");
    } else {
      plugin.open = reinterpret_cast<void* (*)(const char*, double, int, int)>(dlsym(lib, "restock_video_open"));
      plugin.write = reinterpret_cast<int (*)(void*, const unsigned char*, int, int, std::size_t)>(
          dlsym(lib, "restock_video_write"));
      plugin.close = reinterpret_cast<void (*)(void*)>(dlsym(lib, "restock_video_close"));
      if (!plugin.open || !plugin.write || !plugin.close)
        failure = "the video plugin '" + file + "' lacks its entry points";
    }
  }
  if (!failure.empty()) {
    error = failure;
    return nullptr;
  }
  return &plugin;
}

}  // namespace

std::unique_ptr<VideoWriter> VideoWriter::open(const std::string& path, double fps, int width, int height,
                                               std::string& error) {
  const Plugin* plugin = load_plugin(error);
  if (!plugin) return nullptr;
  void* handle = plugin->open(path.c_str(), fps, width, height);
  if (!handle) {
    error = "cannot open '" + path + "' for an MJPG video";
    return nullptr;
  }
  std::unique_ptr<VideoWriter> v(new VideoWriter());
  v->plugin_ = plugin;
  v->handle_ = handle;
  v->width_ = width;
  v->height_ = height;
  return v;
}

VideoWriter::~VideoWriter() {
  if (handle_) plugin_->close(handle_);
}

bool VideoWriter::write(const cv::Mat& bgr) {
  if (bgr.cols != width_ || bgr.rows != height_ || bgr.type() != CV_8UC3) return false;
  if (!plugin_->write(handle_, bgr.data, bgr.cols, bgr.rows, bgr.step)) return false;
  ++frames_;
  return true;
}

}  // namespace restock::simulator::report
