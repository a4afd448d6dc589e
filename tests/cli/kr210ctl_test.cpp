// Runs the real kr210ctl binary and checks what scripts rely on: the exit statuses (0 ok,
// 1 failed, 2 usage or configuration) and the --json keys of fk and ik.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <string>

namespace {

struct Result {
  int status = -1;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& arguments) {
  const std::string command =
      std::string(KR210_BINARY_DIR) + "/tools/kr210ctl " + arguments + " 2>&1";
  Result result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) {
    return result;
  }
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.out.append(buffer.data(), n);
  }
  const int raw = pclose(pipe);
  result.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return result;
}

double number_after(const std::string& text, const std::string& key, int index) {
  const std::regex array("\"" + key + "\":\\[([^\\]]*)\\]");
  std::smatch match;
  if (!std::regex_search(text, match, array)) {
    ADD_FAILURE() << "no key " << key << " in " << text;
    return 0.0;
  }
  std::string values = match[1];
  for (int i = 0; i < index; ++i)
    values = values.substr(values.find(',') + 1);
  return std::stod(values);
}

TEST(Kr210ctlCli, FkJsonAtZeroIsTheDescribedGripperPosition) {
  const Result r = run("fk 0 0 0 0 0 0 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NEAR(number_after(r.out, "position", 0), 2.153, 1e-9);
  EXPECT_NEAR(number_after(r.out, "position", 1), 0.0, 1e-9);
  EXPECT_NEAR(number_after(r.out, "position", 2), 1.946, 1e-9);
  EXPECT_NEAR(number_after(r.out, "quaternion", 3), 1.0, 1e-9);  // identity orientation, w
  EXPECT_NE(r.out.find("\"rpy\":["), std::string::npos);
}

TEST(Kr210ctlCli, IkJsonRoundTripsTheFkPose) {
  // FK of a non-singular pose, then IK of its printed pose: the joints come back as "best".
  const Result fk = run("fk 0.3 0.2 -0.4 0.5 0.7 -0.2 --json");
  ASSERT_EQ(fk.status, 0) << fk.out;
  char pose[256];
  std::snprintf(pose, sizeof pose, "%.12f %.12f %.12f %.12f %.12f %.12f",
                number_after(fk.out, "position", 0), number_after(fk.out, "position", 1),
                number_after(fk.out, "position", 2), number_after(fk.out, "rpy", 0),
                number_after(fk.out, "rpy", 1), number_after(fk.out, "rpy", 2));
  const Result ik = run(std::string("ik ") + pose + " --seed 0.3 0.2 -0.4 0.5 0.7 -0.2 --json");
  ASSERT_EQ(ik.status, 0) << ik.out;
  EXPECT_NE(ik.out.find("\"status\":\"ok\""), std::string::npos) << ik.out;
  std::smatch best;
  ASSERT_TRUE(std::regex_search(ik.out, best, std::regex("\"best\":([0-9]+)"))) << ik.out;
  // The best solution's q: the (best+1)-th "q" array.
  std::string rest = ik.out;
  for (int i = 0; i <= std::stoi(best[1]); ++i)
    rest = rest.substr(rest.find("\"q\":[") + 4);
  const double expected[6] = {0.3, 0.2, -0.4, 0.5, 0.7, -0.2};
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(number_after("\"q\":" + rest, "q", j), expected[j], 1e-6) << ik.out;
  }
}

TEST(Kr210ctlCli, IkOutOfReachIsUnreachableWithStatusOne) {
  const Result r = run("ik 10 0 1 0 0 0 --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("\"status\":\"unreachable\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"best\":null"), std::string::npos) << r.out;
}

TEST(Kr210ctlCli, BadArgumentsExitTwo) {
  EXPECT_EQ(run("fk 0 0 0").status, 2);           // too few numbers
  EXPECT_EQ(run("fk 0 0 zero 0 0 0").status, 2);  // a word where a number belongs
  EXPECT_EQ(run("ik 1 2 3 0 0").status, 2);       // too few numbers
  EXPECT_EQ(run("no-such-command").status, 2);
  EXPECT_EQ(run("plan ptp 0 0 0 0 0 0 --speed 0").status, 2);
}

TEST(Kr210ctlCli, BadConfigFileExitsTwoNamingFileKeyAndLine) {
  const std::string file =
      std::string(KR210_SOURCE_DIR) + "/tests/config/data/robot_unknown_key.yaml";
  const Result r = run("fk 0 0 0 0 0 0 --config " + file);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("robot_unknown_key.yaml:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("unknown key"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("terminate called"), std::string::npos) << r.out;  // no crash or trace
}

// --can-config is read before the bus is opened, so a bad file is reported the same way on a
// machine without CAN. Both commands that drive a backend take it.
TEST(Kr210ctlCli, BadCanConfigFileExitsTwoNamingTheFile) {
  const std::string file =
      std::string(KR210_SOURCE_DIR) + "/tests/config/data/can_unknown_key.yaml";
  for (const std::string command : {"run --backend can --repeat 1 --can-config ",
                                    "pick-place --backend can --clock realtime "
                                    "--target 1 --can-config "}) {
    const Result r = run(command + file);
    EXPECT_EQ(r.status, 2) << command << r.out;
    EXPECT_NE(r.out.find("can_unknown_key.yaml:"), std::string::npos) << command << r.out;
    EXPECT_NE(r.out.find("unknown key"), std::string::npos) << command << r.out;
    EXPECT_EQ(r.out.find("terminate called"), std::string::npos) << command << r.out;
  }
  const Result missing = run("run --backend can --repeat 1 --can-config /nonexistent/can.yaml");
  EXPECT_EQ(missing.status, 2) << missing.out;
  EXPECT_NE(missing.out.find("/nonexistent/can.yaml"), std::string::npos) << missing.out;

  // Without the option the environment's file is read; with it, the option wins.
  ASSERT_EQ(setenv("KR210_CAN_CONFIG", file.c_str(), 1), 0);
  const Result from_env = run("run --backend can --repeat 1");
  const Result option_wins = run("run --backend can --repeat 1 --can-config /nonexistent/b.yaml");
  unsetenv("KR210_CAN_CONFIG");
  EXPECT_EQ(from_env.status, 2) << from_env.out;
  EXPECT_NE(from_env.out.find("can_unknown_key.yaml:"), std::string::npos) << from_env.out;
  EXPECT_EQ(option_wins.status, 2) << option_wins.out;
  EXPECT_NE(option_wins.out.find("/nonexistent/b.yaml"), std::string::npos) << option_wins.out;
  EXPECT_EQ(option_wins.out.find("can_unknown_key.yaml"), std::string::npos) << option_wins.out;
}

}  // namespace
