// Output files (include/r2r/io/output_file.hpp, issue 8 item 1): inputs are never overwritten,
// symlinks and character devices are written through (never renamed over), FIFOs without a reader
// are refused, temporary files are exclusive (a planted "<out>.tmp" symlink is not followed) and
// never left behind, also when the process is killed by SIGTERM in the middle of a write.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "r2r/error.hpp"
#include "r2r/io/output_file.hpp"
#include "shell_util.hpp"
#include "temp_dir_test.hpp"

namespace {

namespace fs = std::filesystem;
using r2r::io::write_output_file;

using r2r_test::slurp;

class OutputFile : public r2r_test::TempDirTest {
 protected:
  OutputFile() : TempDirTest("out") {}
  fs::path p(const std::string& name) const { return dir_ / name; }
  void put(const std::string& name, const std::string& text) const { std::ofstream(p(name), std::ios::binary) << text; }
  /// Every name in the directory (files, links, FIFOs, directories).
  std::set<std::string> names() const {
    std::set<std::string> out;
    for (const auto& e : fs::directory_iterator(dir_)) out.insert(e.path().filename().string());
    return out;
  }
  /// Names of output_file.cpp's temporaries, ".<target name>.tmp-XXXXXX" (mkstemp's six characters).
  static bool is_temporary(const std::string& name, const std::string& target) {
    static const std::regex six("[A-Za-z0-9]{6}");
    const std::string head = "." + target + ".tmp-";
    return name.size() == head.size() + 6 && name.rfind(head, 0) == 0 && std::regex_match(name.substr(head.size()), six);
  }
  int temporaries() const {
    static const std::regex re(R"(^\..+\.tmp-[A-Za-z0-9]{6}$)");
    int n = 0;
    for (const std::string& name : names()) n += std::regex_match(name, re) ? 1 : 0;
    return n;
  }
  /// The directory holds exactly `expected`: no temporary or any other file was left behind.
  void expect_only(const std::set<std::string>& expected) const {
    EXPECT_EQ(names(), expected) << "files left behind or missing";
    EXPECT_EQ(temporaries(), 0);
  }
  std::string error_of(const std::string& path, const std::vector<std::string>& inputs = {}) const {
    try {
      write_output_file(path, "new\n", inputs, "--out");
    } catch (const r2r::ConfigError& e) {
      return e.what();
    }
    ADD_FAILURE() << "expected ConfigError for " << path;
    return "";
  }
};

TEST_F(OutputFile, WritesNewAndReplacesExistingKeepingItsMode) {
  write_output_file(p("a.csv").string(), "one\n");
  EXPECT_EQ(slurp(p("a.csv")), "one\n");
  fs::permissions(p("a.csv"), fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  write_output_file(p("a.csv").string(), "two\n");
  EXPECT_EQ(slurp(p("a.csv")), "two\n");
  EXPECT_EQ(fs::status(p("a.csv")).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  expect_only({"a.csv"});
  EXPECT_EQ(r2r::io::output_temp_files_in_flight(), 0);
}

TEST_F(OutputFile, CreatesMissingParentDirectories) {
  write_output_file(p("x/y/z.csv").string(), "deep\n");
  EXPECT_EQ(slurp(p("x/y/z.csv")), "deep\n");
}

TEST_F(OutputFile, RefusesAnInputByPathSymlinkAndHardLink) {
  put("in.toml", "precious\n");
  fs::create_symlink(p("in.toml"), p("link.toml"));
  fs::create_hard_link(p("in.toml"), p("hard.toml"));
  const std::string in = p("in.toml").string();
  for (const std::string& out : {in, p("link.toml").string(), p("hard.toml").string(),
                                (dir_ / "." / "in.toml").string()}) {
    const std::string msg = error_of(out, {in});
    EXPECT_NE(msg.find("same file as the input"), std::string::npos) << msg;
  }
  // And the other way round: the input named through a link.
  EXPECT_NE(error_of(in, {p("link.toml").string()}).find("same file as the input"), std::string::npos);
  EXPECT_EQ(slurp(p("in.toml")), "precious\n");
  expect_only({"in.toml", "link.toml", "hard.toml"});
}

TEST_F(OutputFile, RefusesDirectoryEmptyPathAndPathUnderAFile) {
  fs::create_directories(p("d"));
  EXPECT_NE(error_of(p("d").string()).find("is a directory"), std::string::npos);
  EXPECT_NE(error_of("").find("empty"), std::string::npos);
  put("f", "x");
  EXPECT_NE(error_of(p("f/out.csv").string()).find("not a directory"), std::string::npos);
  EXPECT_EQ(slurp(p("f")), "x");
  expect_only({"d", "f"});
  EXPECT_TRUE(fs::is_empty(p("d")));
}

TEST_F(OutputFile, WritesThroughASymlinkAndKeepsTheLink) {
  put("target.csv", "old\n");
  fs::create_symlink("target.csv", p("link.csv"));
  write_output_file(p("link.csv").string(), "new\n");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(p("link.csv"))));
  EXPECT_EQ(slurp(p("target.csv")), "new\n");
  expect_only({"target.csv", "link.csv"});
}

TEST_F(OutputFile, RefusesADanglingSymlink) {
  fs::create_symlink(p("nowhere/x.csv"), p("dangling.csv"));
  EXPECT_NE(error_of(p("dangling.csv").string()).find("symbolic link"), std::string::npos);
  EXPECT_FALSE(fs::exists(p("nowhere")));
  expect_only({"dangling.csv"});
}

TEST_F(OutputFile, DoesNotFollowAPlantedTemporaryName) {
  // The old scheme wrote "<out>.tmp" through a symlink an attacker could plant there.
  put("victim", "keep\n");
  fs::create_symlink(p("victim"), p("out.csv.tmp"));
  write_output_file(p("out.csv").string(), "data\n");
  EXPECT_EQ(slurp(p("victim")), "keep\n");
  EXPECT_EQ(slurp(p("out.csv")), "data\n");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(p("out.csv.tmp"))));
  expect_only({"victim", "out.csv.tmp", "out.csv"});
}

TEST_F(OutputFile, WritesThroughDevNullWithoutReplacingIt) {
  write_output_file("/dev/null", "discarded\n");
  struct stat st {};
  ASSERT_EQ(::stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

TEST_F(OutputFile, FifoWithoutReaderIsRefusedAndWithReaderWrittenThrough) {
  ASSERT_EQ(::mkfifo(p("fifo").c_str(), 0600), 0);
  EXPECT_NE(error_of(p("fifo").string()).find("FIFO with no reader"), std::string::npos);
  std::string got;
  const int rfd = ::open(p("fifo").c_str(), O_RDONLY | O_NONBLOCK);  // a reader, opened first
  ASSERT_GE(rfd, 0);
  write_output_file(p("fifo").string(), "through\n");
  char buf[64];
  const ssize_t r = ::read(rfd, buf, sizeof buf);
  ::close(rfd);
  ASSERT_GT(r, 0);
  EXPECT_EQ(std::string(buf, static_cast<std::size_t>(r)), "through\n");
  struct stat st {};
  ASSERT_EQ(::lstat(p("fifo").c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  expect_only({"fifo"});
}

TEST_F(OutputFile, SigtermDuringAWriteLeavesTheOldFileAndNoTemporary) {
  put("big.csv", "old\n");
  const std::string target = p("big.csv").string();
  bool interrupted = false;
  for (int attempt = 0; attempt < 4 && !interrupted; ++attempt) {
    const std::size_t size = (std::size_t{64} << 20) << attempt;  // 64 MiB, doubling
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string text(size, 'x');
      try {
        write_output_file(target, text);
      } catch (...) {
        ::_exit(3);
      }
      ::_exit(0);
    }
    // Wait for the temporary to appear, then interrupt the write.
    const auto t0 = std::chrono::steady_clock::now();
    int status = 0;
    bool exited = false;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      if (std::set<std::string> now = names(); now != std::set<std::string>{"big.csv"}) {  // a temporary, whatever its name
        ::kill(pid, SIGTERM);
        now.erase("big.csv");
        EXPECT_EQ(now.size(), 1u);
        for (const std::string& name : now)
          EXPECT_TRUE(is_temporary(name, "big.csv")) << name << " is not named .big.csv.tmp-XXXXXX";
        break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (!exited) {
      ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    }
    if (WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) {
      interrupted = true;
      EXPECT_EQ(slurp(p("big.csv")), "old\n");  // the old file, untouched
      expect_only({"big.csv"});
    } else {
      put("big.csv", "old\n");  // the write finished first: retry with more data
    }
  }
  if (!interrupted) GTEST_SKIP() << "every write finished before SIGTERM could interrupt it";
}

TEST(CheckQuote, EscapesControlCharactersAndCutsLongText) {
  EXPECT_EQ(r2r::check::quote("a\nb\t\"c\"\x01\x7f"), "\"a\\nb\\t\\\"c\\\"\\x01\\x7f\"");
  const std::string q = r2r::check::quote(std::string(500, 'z'), 20);
  EXPECT_EQ(q, "\"" + std::string(20, 'z') + "...\"");
}

}  // namespace
