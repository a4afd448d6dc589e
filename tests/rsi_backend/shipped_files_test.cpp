// The KRC side shipped in config/rsi/ agrees with the backend and config/rsi.yaml: the ethernet
// XML's SEND list is what the parser reads, its RECEIVE list is what the writer writes, and the
// contexts' limits are the window the backend refuses corrections outside of.
#include "kr210/config/paths.hpp"
#include "kr210/config/rsi.hpp"
#include "kr210/rsi_backend/protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace kr210::rsi {
namespace {

std::string read(const std::string& name) {
  std::ifstream in(std::string(KR210_SOURCE_DIR) + "/config/rsi/" + name);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The text between <tag> and </tag> (the first one).
std::string section(const std::string& xml, const std::string& tag) {
  const auto open = xml.find("<" + tag + ">");
  const auto close = xml.find("</" + tag + ">");
  if (open == std::string::npos || close == std::string::npos || close < open) {
    return {};
  }
  return xml.substr(open, close - open);
}

struct Element {
  std::string tag, type, indx, holdon;
};

std::vector<Element> elements(const std::string& text) {
  std::vector<Element> out;
  const std::regex element(R"(<ELEMENT\s+([^>]*)/>)");
  const std::regex attribute(R"re((\w+)="([^"]*)")re");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), element);
       it != std::sregex_iterator(); ++it) {
    const std::string attrs = (*it)[1];
    std::map<std::string, std::string> a;
    for (auto at = std::sregex_iterator(attrs.begin(), attrs.end(), attribute);
         at != std::sregex_iterator(); ++at) {
      a[(*at)[1]] = (*at)[2];
    }
    out.push_back({a["TAG"], a["TYPE"], a["INDX"], a["HOLDON"]});
  }
  return out;
}

std::string text_of(const std::string& xml, const std::string& tag) {
  const std::regex r("<" + tag + ">([^<]*)</" + tag + ">");
  std::smatch m;
  return std::regex_search(xml, m, r) ? std::string(m[1]) : std::string();
}

const config::RsiConfig& shipped() {
  static const auto c = config::load_rsi_config(config::default_rsi_config_path());
  return c;
}

TEST(RsiShippedFiles, EthernetConfigMatchesRsiYaml) {
  const std::string xml = read("kr210ctl_ethernet.xml");
  ASSERT_FALSE(xml.empty());
  EXPECT_EQ(text_of(xml, "SENTYPE"), shipped().sentype);
  EXPECT_EQ(text_of(xml, "PORT"), std::to_string(shipped().listen_port));
  EXPECT_EQ(text_of(xml, "ONLYSEND"), "FALSE");  // the KRC expects replies
  EXPECT_FALSE(text_of(xml, "IP_NUMBER").empty());
}

TEST(RsiShippedFiles, SendListIsWhatTheParserReads) {
  const auto send = elements(section(read("kr210ctl_ethernet.xml"), "SEND"));
  ASSERT_FALSE(send.empty());
  // A <Rob> with exactly the SEND list's elements (DEF_X -> <X>) parses and sets each flag.
  std::string rob = "<Rob TYPE=\"KUKA\">";
  for (const Element& e : send) {
    ASSERT_EQ(e.tag.rfind("DEF_", 0), 0U) << e.tag;
    ASSERT_EQ(e.indx, "INTERNAL") << e.tag;
    const std::string name = e.tag.substr(4);
    if (name == "RIst" || name == "RSol") {
      rob += "<" + name + " X=\"1\" Y=\"2\" Z=\"3\" A=\"4\" B=\"5\" C=\"6\"/>";
    } else if (name == "AIPos" || name == "ASPos") {
      rob += "<" + name + " A1=\"1\" A2=\"2\" A3=\"3\" A4=\"4\" A5=\"5\" A6=\"6\"/>";
    } else if (name == "Delay") {
      EXPECT_EQ(e.type, "LONG");
      rob += "<Delay D=\"3\"/>";
    } else {
      ADD_FAILURE() << "SEND element " << e.tag << " is not one the backend reads";
    }
  }
  rob += "<IPOC>5</IPOC></Rob>";
  RobPacket p;
  ASSERT_EQ(parse_rob(rob, p), ParseError::none);
  // What the backend needs: AIPos always, ASPos for ak_reference aspos, Delay for its counter.
  EXPECT_TRUE(p.has_aipos);
  EXPECT_EQ(p.has_aspos, true);
  EXPECT_TRUE(shipped().reference == config::RsiReference::aipos || p.has_aspos);
  EXPECT_TRUE(p.has_delay);
  EXPECT_TRUE(p.has_rist && p.has_rsol);
}

TEST(RsiShippedFiles, ReceiveListIsWhatTheWriterWrites) {
  const auto receive = elements(section(read("kr210ctl_ethernet.xml"), "RECEIVE"));
  // Every element the writer writes, in INDX order: AK.A1..A6 (kept when a reply is missing),
  // then Stop (not kept).
  std::array<char, 512> buffer{};
  const std::size_t n = write_sen(buffer, shipped().sentype, Axes{1, 2, 3, 4, 5, 6}, 9, true);
  const std::string sen(buffer.data(), n);
  std::vector<std::string> written;
  const std::regex ak_attr(R"re(\b(A\d)="[^"]*")re");
  const auto ak_open = sen.find("<AK ");
  const std::string ak = sen.substr(ak_open, sen.find("/>", ak_open) - ak_open);
  for (auto it = std::sregex_iterator(ak.begin(), ak.end(), ak_attr); it != std::sregex_iterator();
       ++it) {
    written.push_back("AK." + std::string((*it)[1]));
  }
  if (sen.find("<Stop>") != std::string::npos) {
    written.push_back("Stop");
  }
  ASSERT_EQ(receive.size(), written.size());
  for (std::size_t i = 0; i < receive.size(); ++i) {
    EXPECT_EQ(receive[i].tag, written[i]);
    EXPECT_EQ(receive[i].indx, std::to_string(i + 1));
    const bool stop = receive[i].tag == "Stop";
    EXPECT_EQ(receive[i].type, stop ? "BOOL" : "DOUBLE");
    EXPECT_EQ(receive[i].holdon, stop ? "0" : "1") << receive[i].tag;
  }
}

std::map<std::string, double> parameters(const std::string& xml) {
  std::map<std::string, double> out;
  const std::regex r(R"re(<Parameter[^>]*Name="(\w+)"[^>]*ParamValue="([-0-9.]+)")re");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), r); it != std::sregex_iterator();
       ++it) {
    out[(*it)[1]] = std::stod((*it)[2]);
  }
  return out;
}

TEST(RsiShippedFiles, ContextsUseTheEthernetFileAndTheBackendsWindow) {
  for (const char* name : {"kr210ctl.rsi.xml", "kr210ctl.rsix"}) {
    const std::string xml = read(name);
    ASSERT_FALSE(xml.empty()) << name;
    EXPECT_NE(xml.find("ParamValue=\"kr210ctl_ethernet.xml\""), std::string::npos) << name;
    const auto p = parameters(xml);
    EXPECT_EQ(p.at("Timeout"), 100.0) << name;
    for (int i = 0; i < 6; ++i) {
      const std::string a = std::to_string(i + 1);
      const auto k = static_cast<std::size_t>(i);
      EXPECT_EQ(p.at("LowerLimA" + a), shipped().axiscorr_lower_deg[k]) << name << " A" << a;
      EXPECT_EQ(p.at("UpperLimA" + a), shipped().axiscorr_upper_deg[k]) << name << " A" << a;
      // AXISCORRMON must not stop RSI inside the window the backend allows.
      EXPECT_GE(p.at("MaxA" + a), std::max(std::abs(shipped().axiscorr_lower_deg[k]),
                                           std::abs(shipped().axiscorr_upper_deg[k])))
          << name << " A" << a;
    }
    EXPECT_NE(xml.find("OutIdx=\""), std::string::npos);
  }
}

TEST(RsiShippedFiles, KrlProgramStartsAtHomeWithTheConfiguredCycle) {
  const std::string src = read("kr210ctl_rsi.src");
  ASSERT_FALSE(src.empty());
  EXPECT_NE(src.find("RSI_CREATE(\"kr210ctl.rsix\""), std::string::npos);
  EXPECT_NE(src.find(shipped().cycle_ms == 4 ? "RSI_ON(#ABSOLUTE, #IPO_FAST)"
                                             : "RSI_ON(#ABSOLUTE, #IPO)"),
            std::string::npos);
  EXPECT_NE(src.find("RSI_MOVECORR()"), std::string::npos);
  EXPECT_NE(src.find("RSI_OFF()"), std::string::npos);
  // The start PTP comes before RSI_ON (KSS01443 otherwise) and is HOME, where the window is.
  const auto ptp = src.find("PTP {A1 0, A2 -90, A3 90, A4 0, A5 0, A6 0}");
  ASSERT_NE(ptp, std::string::npos);
  EXPECT_LT(ptp, src.find("= RSI_ON("));
}

}  // namespace
}  // namespace kr210::rsi
