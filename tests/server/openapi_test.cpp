// docs/api/openapi.yaml documents exactly the server's routes: every (method, path) of the
// server's route table is in the file, and the file has no operation the server lacks. The live
// half (every route answers on a running serve) is ServeSim.EveryDocumentedRouteAnswers.
#include "kr210/server/request.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <string>

namespace kr210::server {
namespace {

std::set<std::string> documented_operations() {
  const YAML::Node doc = YAML::LoadFile(std::string(KR210_SOURCE_DIR) + "/docs/api/openapi.yaml");
  std::set<std::string> ops;
  for (const auto& path : doc["paths"]) {
    for (const auto& op : path.second) {
      std::string method = op.first.as<std::string>();
      std::transform(method.begin(), method.end(), method.begin(),
                     [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
      ops.insert(method + " " + path.first.as<std::string>());
    }
  }
  return ops;
}

TEST(ServerOpenApi, DocumentsExactlyTheServersRoutes) {
  const std::set<std::string> documented = documented_operations();
  std::set<std::string> served;
  for (const Route& r : routes()) {
    served.insert(std::string(r.method) + " " + r.path);
  }
  for (const std::string& op : served) {
    EXPECT_TRUE(documented.count(op)) << op << " is served but not in docs/api/openapi.yaml";
  }
  for (const std::string& op : documented) {
    EXPECT_TRUE(served.count(op)) << op << " is in docs/api/openapi.yaml but not served";
  }
  EXPECT_GE(served.size(), 12U);
}

TEST(ServerOpenApi, VersionIsOne) {
  const YAML::Node doc = YAML::LoadFile(std::string(KR210_SOURCE_DIR) + "/docs/api/openapi.yaml");
  EXPECT_EQ(doc["info"]["version"].as<std::string>(), "1");
  for (const Route& r : routes()) {
    EXPECT_EQ(std::string(r.path).rfind("/api/v1/", 0), 0U) << r.path;
  }
}

}  // namespace
}  // namespace kr210::server
