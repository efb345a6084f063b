// Tests of the atomic file writer: a write replaces the whole file and leaves no temporary; a
// write that fails (an unwritable folder, a write cut short by the file size limit, a rename
// onto a folder) names the path and the system's reason and leaves the old file as it was.
#include "files/atomic_file.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

struct ScratchDir {
  fs::path path;
  explicit ScratchDir(const std::string& name)
      : path(fs::temp_directory_path() / ("deepbin_files_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    ::chmod(path.c_str(), 0755);
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  int entries() const { return static_cast<int>(std::distance(fs::directory_iterator(path), fs::directory_iterator())); }
};

std::string text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string failureOf(const fs::path& path, const std::string& contents) {
  try {
    writeFileAtomically(path, contents);
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

TEST(AtomicFile, AWriteReplacesTheWholeFileAndLeavesNoTemporary) {
  ScratchDir dir("replace");
  const fs::path file = dir.path / "summary.json";
  writeFileAtomically(file, std::string(100000, 'a'));
  writeFileAtomically(file, "new\n");
  EXPECT_EQ(text(file), "new\n");
  EXPECT_EQ(dir.entries(), 1);
  AtomicFileWriter streamed(file);
  streamed.append("one,");
  streamed.append(std::string("two"));
  EXPECT_EQ(text(file), "new\n") << "visible before commit";
  // Beside the file (the rename stays on one disk), named by the process.
  EXPECT_EQ(streamed.temporaryPath(), dir.path / ("summary.json.tmp-" + std::to_string(::getpid())));
  streamed.commit();
  EXPECT_EQ(text(file), "one,two");
  EXPECT_EQ(dir.entries(), 1);
  {
    AtomicFileWriter abandoned(file);
    abandoned.append("never");
  }
  EXPECT_EQ(text(file), "one,two");
  EXPECT_EQ(dir.entries(), 1);
}

// The failure message of writing `path` as a user who may not write its folder: this process
// after chmod 0555, or (as root, whom permissions do not stop) a child that became nobody.
std::string failureWithoutWritePermission(const fs::path& folder, const fs::path& path) {
  if (::geteuid() != 0) {
    EXPECT_EQ(::chmod(folder.c_str(), 0555), 0);
    return failureOf(path, "new\n");
  }
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(fds[0]);
    std::string message = "no failure";
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) message = "cannot become nobody";
    else message = failureOf(path, "new\n");
    const ssize_t n = ::write(fds[1], message.data(), message.size());
    ::_exit(n == static_cast<ssize_t>(message.size()) ? 0 : 1);
  }
  ::close(fds[1]);
  std::string message;
  char buffer[512];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof buffer)) > 0;) message.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  return message;
}

TEST(AtomicFile, AnUnwritableFolderKeepsTheOldFileAndIsNamed) {
  ScratchDir dir("unwritable");
  const fs::path file = dir.path / "episodes.csv";
  writeFileAtomically(file, "old\n");
  const std::string message = failureWithoutWritePermission(dir.path, file);
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
  EXPECT_NE(message.find("Permission denied"), std::string::npos) << message;
  EXPECT_EQ(text(file), "old\n");
  EXPECT_EQ(dir.entries(), 1);
}

TEST(AtomicFile, AWriteCutShortKeepsTheOldFileAndRemovesTheTemporary) {
  ScratchDir dir("short");
  const fs::path file = dir.path / "checkpoint.bin";
  writeFileAtomically(file, "old\n");
  // The file size limit makes write() fail with EFBIG part way (as a full disk would).
  struct sigaction ignore {}, previous {};
  ignore.sa_handler = SIG_IGN;
  ASSERT_EQ(::sigaction(SIGXFSZ, &ignore, &previous), 0);
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  rlimit small = saved;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string message = failureOf(file, std::string(100000, 'x'));
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::sigaction(SIGXFSZ, &previous, nullptr);
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
  EXPECT_NE(message.find("too large"), std::string::npos) << message;  // strerror(EFBIG)
  EXPECT_EQ(text(file), "old\n");
  EXPECT_EQ(dir.entries(), 1) << "the temporary is left behind";
}

TEST(AtomicFile, ARenameThatFailsKeepsWhatWasThereAndIsNamed) {
  ScratchDir dir("rename");
  const fs::path target = dir.path / "cache.bin";
  fs::create_directories(target / "inside");  // rename onto a non-empty folder fails
  const std::string message = failureOf(target, "bytes");
  EXPECT_NE(message.find(target.string()), std::string::npos) << message;
  EXPECT_TRUE(fs::is_directory(target / "inside"));
  EXPECT_EQ(dir.entries(), 1);
  const std::string missing = failureOf(dir.path / "no_such_folder" / "x.json", "{}");
  EXPECT_NE(missing.find("no_such_folder"), std::string::npos) << missing;
  EXPECT_NE(missing.find("No such file or directory"), std::string::npos) << missing;
}

}  // namespace
}  // namespace deepbin
