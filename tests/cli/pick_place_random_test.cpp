// kr210ctl pick-place --random: a small campaign through the real binary (label sim), its JSON
// lines and summary, sharding that adds up to the whole, and bad options.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Campaign {
  int status = -1;
  std::vector<nlohmann::json> runs;
  nlohmann::json summary;
  std::string out;
};

Campaign campaign(const std::string& arguments) {
  const std::string command = std::string(KR210_BINARY_DIR) + "/tools/kr210ctl pick-place --json " +
                              arguments + " 2>/dev/null";
  Campaign c;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) {
    return c;
  }
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    c.out.append(buffer.data(), n);
  }
  const int raw = pclose(pipe);
  c.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::istringstream lines(c.out);
  std::string line;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) {
      ADD_FAILURE() << "not JSON: " << line;
    } else if (j.contains("summary")) {
      c.summary = j["summary"];
    } else {
      c.runs.push_back(j);
    }
  }
  return c;
}

TEST(PickPlaceRandomSim, ACampaignPrintsOneLinePerRunAndASummary) {
  const Campaign all = campaign("--random 4 --seed 5 --jobs 2");
  ASSERT_EQ(all.runs.size(), 4u) << all.out;
  int placed = 0;
  for (std::size_t i = 0; i < all.runs.size(); ++i) {
    const auto& r = all.runs[i];
    EXPECT_EQ(r["index"], static_cast<int>(i));  // index order, whatever job ran it
    ASSERT_TRUE(r["target"].is_array());
    EXPECT_GE(r["target"][0].get<double>(), 2.55);
    EXPECT_LE(r["target"][0].get<double>(), 2.75);
    // Placed, or refused before motion with a reason: never failed in motion.
    EXPECT_TRUE(r["placed"].get<bool>() || r["refused"].get<bool>()) << r.dump();
    EXPECT_EQ(r["refused"].get<bool>(), r["reason"].is_string()) << r.dump();
    placed += r["placed"].get<bool>() ? 1 : 0;
    EXPECT_GT(r["planning_time_s"].get<double>(), 0.0);
  }
  EXPECT_GE(placed, 2);
  EXPECT_EQ(all.status, placed == 4 ? 0 : 1);
  EXPECT_EQ(all.summary["runs"], 4);
  EXPECT_EQ(all.summary["placed"], placed);
  EXPECT_EQ(all.summary["failed_in_motion"], 0);
  EXPECT_GT(all.summary["cycle_time_s"]["max"].get<double>(),
            all.summary["cycle_time_s"]["p50"].get<double>() - 1e-9);

  // Shard 1/2 is runs 1 and 3 of the same campaign, bit for bit (one job, another process).
  const Campaign shard = campaign("--random 4 --seed 5 --shard 1/2");
  ASSERT_EQ(shard.runs.size(), 2u) << shard.out;
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& whole = all.runs[2 * k + 1];
    EXPECT_EQ(shard.runs[k]["index"], whole["index"]);
    EXPECT_EQ(shard.runs[k]["target"], whole["target"]);
    EXPECT_EQ(shard.runs[k]["cycles"], whole["cycles"]);
    EXPECT_EQ(shard.runs[k]["object_final"], whole["object_final"]);
  }
  EXPECT_EQ(shard.summary["shard"], nlohmann::json::array({1, 2}));
}

TEST(PickPlaceRandom, BadCampaignOptionsExitTwo) {
  EXPECT_EQ(campaign("--random 3 --shard 2/2").status, 2);
  EXPECT_EQ(campaign("--random 3 --shard x").status, 2);
  EXPECT_EQ(campaign("--random 3 --jobs 0").status, 2);
  EXPECT_EQ(campaign("--random 3 --target 2").status, 2);
  EXPECT_EQ(campaign("--random 3 --backend loopback").status, 2);
}

}  // namespace
