// systemd/: the units pass systemd-analyze verify and score 2.0 or lower (safe) on
// systemd-analyze security --offline=yes.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "support/process.hpp"

namespace coverd::testing {
namespace {

namespace fs = std::filesystem;
const std::string kAnalyze = "/usr/bin/systemd-analyze";
const fs::path kUnits = COVERD_SOURCE_DIR "/systemd";

// The units in a folder of their own, ExecStart naming the coverd just built.
struct UnitDir {
  fs::path path = fs::temp_directory_path() / ("coverd-units-" + std::to_string(::getpid()));
  UnitDir() {
    fs::create_directories(path);
    std::ifstream in(kUnits / "coverd.service");
    std::stringstream text;
    text << in.rdbuf();
    std::ofstream(path / "coverd.service") << std::regex_replace(
        text.str(), std::regex("/usr/bin/coverd"), COVERD_BINARY_DIR "/coverd");
    fs::copy_file(kUnits / "coverd.socket", path / "coverd.socket",
                  fs::copy_options::overwrite_existing);
  }
  // With systemd/coverd-http.conf as a drop-in, as the README says to install it.
  void add_http_drop_in() {
    fs::create_directories(path / "coverd.service.d");
    fs::copy_file(kUnits / "coverd-http.conf", path / "coverd.service.d" / "http.conf",
                  fs::copy_options::overwrite_existing);
  }
  ~UnitDir() { fs::remove_all(path); }
};

// systemd-analyze security's overall exposure of the folder's coverd.service, and its report.
std::pair<double, std::string> exposure(const UnitDir& dir) {
  const auto r = run({kAnalyze, "security", "--offline=yes", "--no-pager",
                      (dir.path / "coverd.service").string()});
  std::smatch m;
  if (!std::regex_search(r.out, m, std::regex("Overall exposure level for [^:]+: ([0-9.]+)"))) {
    ADD_FAILURE() << r.out << r.err;
    return {99.0, r.out};
  }
  return {std::stod(m[1]), r.out};
}

// systemd-analyze verify of the folder's two units: passes, with no warning about them.
void expect_verified(const UnitDir& dir) {
  const auto r = run({kAnalyze, "verify", (dir.path / "coverd.service").string(),
                      (dir.path / "coverd.socket").string()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("coverd"), std::string::npos) << r.err;
}

TEST(SystemdUnits, VerifyCleanly) {
  if (::access(kAnalyze.c_str(), X_OK) != 0) GTEST_SKIP() << "systemd-analyze is absent";
  expect_verified(UnitDir());
}

TEST(SystemdUnits, SecurityExposureIsAtMostTwo) {
  if (::access(kAnalyze.c_str(), X_OK) != 0) GTEST_SKIP() << "systemd-analyze is absent";
  UnitDir dir;
  const double score = exposure(dir).first;
  std::printf("systemd-analyze security --offline=yes: %.1f\n", score);
  EXPECT_LE(score, 2.0);
}

// http.listen under systemd: the drop-in opens loopback TCP and nothing more.
TEST(SystemdUnits, TheHttpDropInVerifiesAndStaysAtMostTwo) {
  if (::access(kAnalyze.c_str(), X_OK) != 0) GTEST_SKIP() << "systemd-analyze is absent";
  UnitDir dir;
  dir.add_http_drop_in();
  expect_verified(dir);
  const auto [score, report] = exposure(dir);
  std::printf("systemd-analyze security --offline=yes with the http drop-in: %.1f\n", score);
  EXPECT_LE(score, 2.0);
  // The drop-in is read: the network it opens shows up as exposed (a cross, not a tick).
  EXPECT_NE(report.find("\u2717 PrivateNetwork="), std::string::npos) << report;
}

TEST(SystemdUnits, SysusersEntryIsValid) {
  const std::string sysusers = "/usr/bin/systemd-sysusers";
  if (::access(sysusers.c_str(), X_OK) != 0) GTEST_SKIP() << "systemd-sysusers is absent";
  const fs::path root = fs::temp_directory_path() / ("coverd-root-" + std::to_string(::getpid()));
  fs::create_directories(root / "etc");
  const auto r = run(
      {sysusers, "--root=" + root.string(), "--dry-run", (kUnits / "coverd.sysusers").string()});
  fs::remove_all(root);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("coverd"), std::string::npos) << r.err;
}

// In a tree of its own: sysusers makes the coverd user, then tmpfiles its records folder, and
// hides the configuration (which may hold http.token) from other users.
TEST(SystemdUnits, TmpfilesMakeTheRecordsAndHideTheConfiguration) {
  const std::string sysusers = "/usr/bin/systemd-sysusers", tmpfiles = "/usr/bin/systemd-tmpfiles";
  if (::access(sysusers.c_str(), X_OK) != 0 || ::access(tmpfiles.c_str(), X_OK) != 0)
    GTEST_SKIP() << "systemd-sysusers or systemd-tmpfiles is absent";
  // Its chown to coverd needs root, even in a tree of its own.
  if (::geteuid() != 0) GTEST_SKIP() << "systemd-tmpfiles --create chowns: root only";
  const fs::path root =
      fs::temp_directory_path() / ("coverd-tmpfiles-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "etc/coverd");
  std::ofstream(root / "etc/coverd/coverd.json") << "{}\n";
  fs::permissions(root / "etc/coverd/coverd.json", fs::perms(0644));
  const auto users =
      run({sysusers, "--root=" + root.string(), (kUnits / "coverd.sysusers").string()});
  const auto files =
      run({tmpfiles, "--create", "--root=" + root.string(), (kUnits / "coverd.tmpfiles").string()});
  const auto config_mode = fs::status(root / "etc/coverd/coverd.json").permissions();
  const bool runs = fs::is_directory(root / "var/lib/coverd/runs");
  const auto runs_mode = fs::status(root / "var/lib/coverd/runs").permissions();
  fs::remove_all(root);
  ASSERT_EQ(users.code, 0) << users.err;
  ASSERT_EQ(files.code, 0) << files.err;
  EXPECT_EQ(config_mode, fs::perms(0640));
  EXPECT_TRUE(runs);
  EXPECT_EQ(runs_mode, fs::perms(0750));
}

// systemd/'s part of cmake --install, at a prefix of its own (its own install script: the build
// tree's install manifest is left alone): the units name the binary, the configuration and the
// documentation where they go.
TEST(SystemdUnits, AnInstallNamesItsOwnPlaces) {
  const fs::path prefix =
      fs::temp_directory_path() / ("coverd-install-" + std::to_string(::getpid()));
  fs::remove_all(prefix);
  const auto r = run({"cmake", "-DCMAKE_INSTALL_PREFIX=" + prefix.string(), "-P",
                      COVERD_BINARY_DIR "/systemd/cmake_install.cmake"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(prefix / "lib/systemd/system/coverd.service");
  std::stringstream unit;
  unit << in.rdbuf();
  const std::string config = (prefix / "etc/coverd/coverd.json").string();
  EXPECT_NE(unit.str().find("ExecStart=" + (prefix / "bin/coverd").string() + " daemon --config " +
                            config),
            std::string::npos)
      << unit.str();
  EXPECT_NE(
      unit.str().find("Documentation=file:" + (prefix / "share/doc/coverd/README.md").string()),
      std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(prefix / "lib/systemd/system/coverd.socket"));
  std::ifstream tmpfiles_in(prefix / "lib/tmpfiles.d/coverd.conf");
  std::stringstream tmpfiles;
  tmpfiles << tmpfiles_in.rdbuf();
  EXPECT_NE(tmpfiles.str().find("z " + config + " 0640 root coverd"), std::string::npos)
      << tmpfiles.str();
  EXPECT_TRUE(fs::is_regular_file(prefix / "lib/modules-load.d/coverd.conf"));
  EXPECT_TRUE(fs::is_regular_file(prefix / "lib/sysusers.d/coverd.conf"));
  EXPECT_EQ(run({COVERD_BINARY_DIR "/coverd", "daemon", "--check-config", config}).code, 0);
  // Installed again (an update), the lab's edited configuration stays as it was edited.
  std::ofstream(config, std::ios::app) << "\n";
  const auto size = fs::file_size(config);
  const auto again = run({"cmake", "-DCMAKE_INSTALL_PREFIX=" + prefix.string(), "-P",
                          COVERD_BINARY_DIR "/systemd/cmake_install.cmake"});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(fs::file_size(config), size) << "the installed configuration was replaced";
  EXPECT_NE(again.out.find("Kept: " + config), std::string::npos) << again.out;
  fs::remove_all(prefix);
}

TEST(SystemdUnits, TheSocketAndTheServiceAgree) {
  std::ifstream socket(kUnits / "coverd.socket");
  std::stringstream s;
  s << socket.rdbuf();
  EXPECT_NE(s.str().find("ListenStream=/run/coverd/control.sock"), std::string::npos);
  EXPECT_NE(s.str().find("SocketMode=0660"), std::string::npos);
  EXPECT_NE(s.str().find("SocketGroup=coverd"), std::string::npos);
  std::ifstream service(kUnits / "coverd.service");
  std::stringstream v;
  v << service.rdbuf();
  for (const char* line :
       {"Type=notify", "WatchdogSec=", "Restart=on-failure", "SupplementaryGroups=dialout video",
        "RuntimeDirectory=coverd", "StateDirectory=coverd", "DevicePolicy=closed",
        "DeviceAllow=char-video4linux rw"})
    EXPECT_NE(v.str().find(line), std::string::npos) << line;
}

}  // namespace
}  // namespace coverd::testing
