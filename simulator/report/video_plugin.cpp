// The video writer plugin: OpenCV's VideoWriter (MJPG in AVI) behind a C interface, built as its
// own module and loaded only by a run that writes a video (report/video.h). Debian's videoio
// brings some 240 shared libraries with it; no other command should pay for loading them.
#include <cstddef>
#include <new>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

extern "C" {

void* restock_video_open(const char* path, double fps, int width, int height) {
  auto* writer = new (std::nothrow) cv::VideoWriter();
  if (!writer) return nullptr;
  try {
    // OpenCV's own MJPG encoder and AVI container: no codec library needed.
    if (writer->open(path, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                     cv::Size(width, height), true) &&
        writer->isOpened())
      return writer;
  } catch (const cv::Exception&) {
  }
  delete writer;
  return nullptr;
}

int restock_video_write(void* handle, const unsigned char* bgr, int width, int height, std::size_t step) {
  auto* writer = static_cast<cv::VideoWriter*>(handle);
  try {
    const cv::Mat frame(height, width, CV_8UC3, const_cast<unsigned char*>(bgr), step);
    writer->write(frame);
    return 1;
  } catch (const cv::Exception&) {
    return 0;
  }
}

void restock_video_close(void* handle) {
  auto* writer = static_cast<cv::VideoWriter*>(handle);
  writer->release();
  delete writer;
}

}  // extern "C"
