#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

#include "config/config.hpp"
#include "config/error.hpp"
#include "config/json_reader.hpp"
#include "config/world.hpp"
#include "polygon_area.hpp"

namespace coverd::config {
namespace {

namespace fs = std::filesystem;
using detail::ObjectReader;
using detail::Reader;
using nlohmann::json;
using test_geometry::signed_area;

// A file under a directory unique to the running test.
fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return fs::temp_directory_path() / ("coverd-test-config-" + std::string(info->test_suite_name()) +
                                      "-" + info->name() + "-" + std::to_string(::getpid()));
}

fs::path write_file(const std::string& name, const std::string& text) {
  fs::create_directories((test_dir() / name).parent_path());
  const fs::path path = test_dir() / name;
  std::ofstream(path) << text;
  return path;
}

class Files : public ::testing::Test {
 protected:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(test_dir(), ec);
  }
};

InputError error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError";
  return InputError("", "", "");
}

TEST(SharedWorlds, AllLoadWithTheirObstacles) {
  const std::pair<const char*, std::size_t> worlds[] = {
      {"paper-tray", 3}, {"one-block", 1}, {"five-blocks", 5}, {"open-tray", 0}};
  for (const auto& [name, count] : worlds) {
    const fs::path path = fs::path(COVERD_SOURCE_DIR) / "worlds" / (std::string(name) + ".json");
    const World w = load_world(path);
    EXPECT_EQ(w.name, name);
    EXPECT_DOUBLE_EQ(w.width_m, 0.75);
    EXPECT_DOUBLE_EQ(w.height_m, 0.75);
    ASSERT_EQ(w.obstacles.size(), count) << name;
    for (const auto& poly : w.obstacles) {
      EXPECT_EQ(poly.size(), 4u);
      EXPECT_GT(signed_area(poly), 0.0) << name;
    }
  }
}

TEST(SharedWorlds, NoOtherWorldFilesUntested) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(COVERD_SOURCE_DIR) / "worlds")) {
    if (entry.path().extension() != ".json") continue;
    EXPECT_NO_THROW(load_world(entry.path())) << entry.path();
    ++n;
  }
  EXPECT_GE(n, 4u);
}

TEST_F(Files, UnreadableFile) {
  const InputError e = error_of([] { load_world("/nonexistent/coverd/world.json"); });
  EXPECT_EQ(e.file(), "/nonexistent/coverd/world.json");
  EXPECT_EQ(e.key(), "");
  EXPECT_STREQ(e.what(), "/nonexistent/coverd/world.json: cannot read: No such file or directory");
}

TEST_F(Files, DirectoryIsUnreadable) {
  const fs::path dir = write_file("x", "").parent_path();
  const InputError e = error_of([&] { load_config(dir); });
  EXPECT_NE(std::string(e.what()).find("cannot read: Is a directory"), std::string::npos)
      << e.what();
}

// A world file without "name" goes by its file's name, not by "" (a blank in the log).
TEST_F(Files, AWorldWithoutANameGoesByItsFilesName) {
  const fs::path path = write_file("lab-tray.json", R"({"arena": {"width_m": 0.75,
    "height_m": 0.75}, "start": {"x_m": 0.035, "y_m": 0.035, "theta_deg": 0}})");
  EXPECT_EQ(load_world(path).name, "lab-tray");
}

TEST_F(Files, BadJsonReportsLineAndColumn) {
  const fs::path path = write_file("bad.json", "{\n  \"name\": \"x\",\n  \"arena\": nope\n}\n");
  const InputError e = error_of([&] { load_world(path); });
  EXPECT_EQ(e.file(), path.string());
  EXPECT_EQ(e.key(), "");
  const std::string what = e.what();
  EXPECT_NE(what.find(": invalid JSON at line 3, column 13: "), std::string::npos) << what;
  EXPECT_EQ(what.find("json.exception"), std::string::npos) << what;
}

// nlohmann keeps the last of two equal keys: a file with two "arena" objects meant the second.
TEST_F(Files, ADuplicateKeyIsNamed) {
  const fs::path path = write_file("dup.json", R"({"arena": {"width_m": 0.75, "height_m": 0.75},
    "obstacles": [{"rect": [0.1, 0.1, 0.1, 0.1]}, [], {"rect": [0.3, 0.3, 0.1, 0.1],
    "rect": [0.4, 0.4, 0.1, 0.1]}], "start": {"x_m": 0.035, "y_m": 0.035, "theta_deg": 0}})");
  const InputError e = error_of([&] { load_world(path); });
  EXPECT_EQ(e.key(), "obstacles[2].rect") << e.what();
  EXPECT_NE(std::string(e.what()).find("duplicate key"), std::string::npos) << e.what();
  const fs::path twice = write_file("twice.json", R"({"serial": {"baud": 9600},
    "serial": {"baud": 19200}})");
  EXPECT_EQ(error_of([&] { load_config(twice); }).key(), "serial");
  // The same key in two objects is no duplicate.
  const fs::path fine = write_file("fine.json", R"({"serial": {"baud": 9600},
    "emulator": {"clock": "lockstep"}, "camera": {"source": "none"}})");
  EXPECT_NO_THROW(load_config(fine));
}

TEST_F(Files, TruncatedJsonReportsLastLine) {
  const fs::path path = write_file("cut.json", "{\"serial\": {\n\"baud\": 9600,\n");
  const InputError e = error_of([&] { load_config(path); });
  EXPECT_NE(std::string(e.what()).find("invalid JSON at line 3, column 1: "), std::string::npos)
      << e.what();
}

TEST_F(Files, TrailingGarbageReportsItsLine) {
  const fs::path path = write_file("garbage.json", "{}\n\n\n  ]\n");
  const InputError e = error_of([&] { load_config(path); });
  EXPECT_NE(std::string(e.what()).find("invalid JSON at line 4, column 3: "), std::string::npos)
      << e.what();
}

TEST_F(Files, EmptyFileIsInvalidJson) {
  const fs::path path = write_file("empty.json", "");
  const InputError e = error_of([&] { load_config(path); });
  EXPECT_NE(std::string(e.what()).find("invalid JSON at line 1, column 1: "), std::string::npos)
      << e.what();
}

TEST_F(Files, LoadConfigSetsSource) {
  const fs::path path = write_file("coverd.json", R"({"serial": {"baud": 9600}})");
  const Config c = load_config(path);
  EXPECT_EQ(c.source, path);
  EXPECT_EQ(c.serial.baud, 9600);
}

// Under systemd the working directory is /: a relative path in the file is the file's folder's.
TEST_F(Files, RelativePathsAreTakenFromTheConfigFilesFolder) {
  const fs::path path = write_file("lab/coverd.json", R"({
    "world": "tray.json",
    "camera": {"source": "file:videos/run.avi", "reference": "../ref.png"},
    "control": {"socket": "run/control.sock"},
    "records": {"dir": "runs"}})");
  const fs::path folder = path.parent_path();
  const Config c = load_config(path);
  EXPECT_EQ(c.world, (folder / "tray.json").string());
  EXPECT_EQ(c.camera.source, "file:" + (folder / "videos/run.avi").string());
  EXPECT_EQ(c.camera.reference, (folder.parent_path() / "ref.png").string());
  EXPECT_EQ(c.control_socket, (folder / "run/control.sock").string());
  EXPECT_EQ(c.records_dir, (folder / "runs").string());
  // Absolute paths and the other sources stay as written.
  const fs::path absolute = write_file("abs.json", R"({
    "camera": {"source": "v4l2:/dev/video0", "reference": "/srv/ref.png"},
    "records": {"dir": "/var/lib/coverd/runs"}})");
  const Config a = load_config(absolute);
  EXPECT_EQ(a.camera.source, "v4l2:/dev/video0");
  EXPECT_EQ(a.camera.reference, "/srv/ref.png");
  EXPECT_EQ(a.records_dir, "/var/lib/coverd/runs");
  EXPECT_EQ(a.control_socket, "/run/coverd/control.sock");
}

TEST_F(Files, ValidationErrorNamesFile) {
  const fs::path path = write_file("coverd.json", R"({"serial": {"baudrate": 9600}})");
  const InputError e = error_of([&] { load_config(path); });
  EXPECT_EQ(e.file(), path.string());
  EXPECT_EQ(e.key(), "serial.baudrate");
  EXPECT_EQ(std::string(e.what()).rfind(path.string() + ": serial.baudrate: unknown key", 0), 0u)
      << e.what();
}

TEST(Reader, DescribesTypes) {
  EXPECT_EQ(detail::describe(json()), "null");
  EXPECT_EQ(detail::describe(json(false)), "the boolean false");
  EXPECT_EQ(detail::describe(json(-3)), "the number -3");
  EXPECT_EQ(detail::describe(json(7u)), "the number 7");
  EXPECT_EQ(detail::describe(json(0.1)), "the number 0.1");
  EXPECT_EQ(detail::describe(json("a\"b")), "the string \"a\\\"b\"");
  EXPECT_EQ(detail::describe(json::array({1})), "an array of 1 element");
  EXPECT_EQ(detail::describe(json::object()), "an object");
  const std::string longer = detail::describe(json(std::string(200, 'x')));
  EXPECT_LT(longer.size(), 70u);
  EXPECT_NE(longer.find("..."), std::string::npos);
}

TEST(Reader, IntegerRules) {
  const std::string src = "f";
  EXPECT_EQ(Reader(json(5), src, "k").integer(), 5);
  EXPECT_EQ(Reader(json(5.0), src, "k").integer(), 5);
  EXPECT_EQ(Reader(json(-5), src, "k").integer(-10, 0), -5);
  EXPECT_THROW(Reader(json(5.5), src, "k").integer(), InputError);
  EXPECT_THROW(Reader(json("5"), src, "k").integer(), InputError);
  EXPECT_THROW(Reader(json(true), src, "k").integer(), InputError);
  EXPECT_THROW(Reader(json(1e300), src, "k").integer(), InputError);
  EXPECT_THROW(Reader(json(-1), src, "k").integer(0, 10), InputError);
  EXPECT_THROW(Reader(json(std::int64_t{1} << 40), src, "k").integer(), InputError);
}

TEST(Reader, NumberRules) {
  const std::string src = "f";
  EXPECT_DOUBLE_EQ(Reader(json(2), src, "k").number(), 2.0);
  EXPECT_THROW(Reader(json("2"), src, "k").number(), InputError);
  EXPECT_THROW(Reader(json(std::numeric_limits<double>::infinity()), src, "k").number(),
               InputError);
  EXPECT_THROW(Reader(json(nullptr), src, "k").number(), InputError);
}

TEST(Reader, ObjectTracksKeyPathAndConsumedKeys) {
  const std::string src = "f.json";
  const json doc = json::parse(R"({"a": {"b": [1, {"c": 2, "d": 3}]}})");
  ObjectReader top = Reader(doc, src, "").object();
  const Reader a = top.required("a", "an object");
  top.finish();
  ObjectReader ao = a.object();
  const Reader b = ao.required("b", "an array");
  EXPECT_EQ(b.path(), "a.b");
  b.array("an array", 2, 2);
  ObjectReader inner = b.at(1).object();
  EXPECT_EQ(inner.required("c", "a number").path(), "a.b[1].c");
  EXPECT_FALSE(inner.optional("e").has_value());
  const InputError e = error_of([&] { inner.finish(); });
  EXPECT_EQ(e.key(), "a.b[1].d");
  EXPECT_STREQ(e.what(), "f.json: a.b[1].d: unknown key; expected one of: c, e");
  const InputError m = error_of([&] { inner.required("z", "a number"); });
  EXPECT_EQ(m.key(), "a.b[1].z");
}

}  // namespace
}  // namespace coverd::config
