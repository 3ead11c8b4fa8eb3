#include "apps/video_writer.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

extern char** environ;

namespace tdm::apps {

Result<std::unique_ptr<VideoWriter>> VideoWriter::Open(const std::string& path, int width, int height, double fps) {
  if (width < 2 || height < 2 || width % 2 != 0 || height % 2 != 0) {
    return InvalidArgumentError(fmt::format("VideoWriter: frame {}x{}, expected even sizes", width, height));
  }
  if (!(fps > 0 && fps <= 1000))
    return InvalidArgumentError(fmt::format("VideoWriter: fps {}, expected (0, 1000]", fps));
  // a closed reader must be an error from write(), not a SIGPIPE that ends the process
  signal(SIGPIPE, SIG_IGN);
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) return UnavailableError(fmt::format("VideoWriter: pipe: {}", strerror(errno)));
  const std::string size = fmt::format("{}x{}", width, height), rate = fmt::format("{}", fps);
  std::vector<std::string> args = {"ffmpeg",   "-hide_banner", "-loglevel", "error",    "-nostdin", "-y", "-f",
                                   "rawvideo", "-pix_fmt",     "rgb24",     "-s",       size,       "-r", rate,
                                   "-i",       "pipe:0",       "-an",       "-pix_fmt", "yuv420p",  path};
  // -nostdin stops ffmpeg's key handling on stdin, not the "pipe:0" input
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[0], STDIN_FILENO);
  pid_t pid = -1;
  const int spawned = posix_spawnp(&pid, "ffmpeg", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[0]);
  if (spawned != 0) {
    close(pipe_fds[1]);
    return UnavailableError(fmt::format(
        "VideoWriter: cannot start ffmpeg ({}); a video needs it: apt-get install ffmpeg", strerror(spawned)));
  }
  std::unique_ptr<VideoWriter> writer(new VideoWriter());
  writer->path_ = path;
  writer->width_ = width;
  writer->height_ = height;
  writer->fd_ = pipe_fds[1];
  writer->pid_ = pid;
  return writer;
}

VideoWriter::~VideoWriter() { (void)Close(); }

Status VideoWriter::Write(const std::vector<uint8_t>& frame) {
  const size_t expected = static_cast<size_t>(width_) * height_ * 3;
  if (frame.size() != expected) {
    return InvalidArgumentError(fmt::format("VideoWriter: a frame of {} bytes, expected {} ({}x{} rgb24)", frame.size(),
                                            expected, width_, height_));
  }
  if (fd_ < 0) return FailedPreconditionError("VideoWriter: closed");
  for (size_t done = 0; done < frame.size();) {
    const ssize_t n = write(fd_, frame.data() + done, frame.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      return UnavailableError(
          fmt::format("VideoWriter: ffmpeg stopped reading {} (see its message above): {}", path_, strerror(errno)));
    }
    done += static_cast<size_t>(n);
  }
  ++frames_;
  return OkStatus();
}

Status VideoWriter::Close() {
  if (fd_ >= 0) {
    close(fd_);
    fd_ = -1;
  }
  if (pid_ < 0) return OkStatus();
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return UnavailableError(fmt::format("VideoWriter: ffmpeg failed writing {} (exit status {}; its message is above)",
                                        path_, WIFEXITED(status) ? WEXITSTATUS(status) : -1));
  }
  return OkStatus();
}

}  // namespace tdm::apps
