// camera.avi: frames written through the video plugin read back with OpenCV's VideoCapture, the
// same number, the same size, close to the pictures written (MJPG is lossy).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "simulator/report/video.h"

namespace restock::simulator {
namespace {

namespace fs = std::filesystem;

TEST(Video, FramesWrittenReadBack) {
  const fs::path file = fs::path(::testing::TempDir()) / ("restock_video_" + std::to_string(::getpid()) + ".avi");
  std::string why;
  auto video = report::VideoWriter::open(file.string(), 5, 320, 240, why);
  ASSERT_TRUE(video) << why;
  std::vector<cv::Mat> written;
  for (int i = 0; i < 12; ++i) {
    cv::Mat frame(240, 320, CV_8UC3, cv::Scalar(40, 80, 120));
    cv::rectangle(frame, cv::Rect(10 + 20 * i, 60, 40, 40), cv::Scalar(255, 255, 255), cv::FILLED);
    ASSERT_TRUE(video->write(frame));
    written.push_back(frame);
  }
  EXPECT_FALSE(video->write(cv::Mat(10, 10, CV_8UC3))) << "a frame of another size is refused";
  EXPECT_EQ(video->frames(), 12);
  video.reset();  // closes the file

  cv::VideoCapture in(file.string());
  ASSERT_TRUE(in.isOpened());
  int n = 0;
  cv::Mat frame;
  while (in.read(frame)) {
    ASSERT_EQ(frame.size(), cv::Size(320, 240));
    ASSERT_LT(n, 12);
    EXPECT_LT(cv::norm(frame, written[n], cv::NORM_L1) / frame.total() / 3, 6.0) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(n, 12);
  fs::remove(file);
}

TEST(Video, UnwritableFileGivesAReason) {
  std::string why;
  EXPECT_FALSE(report::VideoWriter::open("/nonexistent-folder/camera.avi", 5, 320, 240, why));
  EXPECT_NE(why.find("/nonexistent-folder/camera.avi"), std::string::npos) << why;
}

}  // namespace
}  // namespace restock::simulator
