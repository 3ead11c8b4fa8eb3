#pragma once
// VideoWriter: RGB frames into a video file through ffmpeg (Debian: apt-get install ffmpeg),
// which picks the container and codec from the file's extension (.mp4: H.264). Frames go to
// ffmpeg's stdin as raw rgb24; nothing is buffered here.
//
// Errors: Unavailable when ffmpeg cannot be started (saying what to install) or exits with
// an error (its message is on stderr); InvalidArgument for a frame of the wrong size.

#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"

namespace tdm::apps {

class VideoWriter {
 public:
  // Starts ffmpeg writing `path` (replaced if it exists) from width x height frames at `fps`.
  static Result<std::unique_ptr<VideoWriter>> Open(const std::string& path, int width, int height, double fps);
  ~VideoWriter();  // closes (as Close) if still open
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // One frame: height x width x 3 bytes, top row first.
  Status Write(const std::vector<uint8_t>& frame);
  // Ends the stream and waits for ffmpeg; its failure is the error.
  Status Close();
  int64_t frames() const { return frames_; }

 private:
  VideoWriter() = default;
  std::string path_;
  int width_ = 0, height_ = 0;
  int fd_ = -1;  // ffmpeg's stdin
  pid_t pid_ = -1;
  int64_t frames_ = 0;
};

}  // namespace tdm::apps
