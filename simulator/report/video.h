// camera.avi: the head camera's frames over a run, as MJPG in AVI, written by OpenCV's
// VideoWriter in a plugin module loaded when the first video is opened (video_plugin.cpp).
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace restock::simulator::report {

class VideoWriter {
 public:
  /// nullptr with the reason in `error` when the plugin does not load or the file cannot be
  /// opened. The plugin is the one built with restock, or the file RESTOCK_VIDEO_PLUGIN names.
  static std::unique_ptr<VideoWriter> open(const std::string& path, double fps, int width, int height,
                                           std::string& error);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  /// Appends a BGR frame of the video's size; false when it could not be written.
  bool write(const cv::Mat& bgr);
  int frames() const { return frames_; }

  struct Plugin;  // the plugin's entry points

 private:
  VideoWriter() = default;
  const Plugin* plugin_ = nullptr;
  void* handle_ = nullptr;
  int width_ = 0, height_ = 0, frames_ = 0;
};

}  // namespace restock::simulator::report
