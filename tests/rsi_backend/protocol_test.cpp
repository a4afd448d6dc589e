#include "kr210/rsi_backend/protocol.hpp"
#include "alloc_guard.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace kr210::rsi {
namespace {

RobPacket sample_packet() {
  RobPacket p;
  p.has_rist = p.has_rsol = p.has_aipos = p.has_aspos = p.has_delay = true;
  p.rist = {1845.5, -0.25, 1946.0, 180.0, -0.5, 179.9};
  p.rsol = {1845.0, 0.0, 1946.0, 180.0, 0.0, 180.0};
  p.aipos_deg = {0.1234, -90.0, 90.0, -12.5, 0.0, 359.9};
  p.aspos_deg = {0.0, -89.5, 90.25, 0.0, -124.0, 0.0};
  p.delay = 42;
  p.ipoc = 123645634563ULL;
  return p;
}

TEST(RsiProtocol, RobRoundTrip) {
  std::array<char, 1024> buffer{};
  const RobPacket in = sample_packet();
  const std::size_t n = write_rob(buffer, in);
  ASSERT_GT(n, 0U);
  RobPacket out;
  ASSERT_EQ(parse_rob(std::string_view(buffer.data(), n), out), ParseError::none);
  EXPECT_TRUE(out.has_rist && out.has_rsol && out.has_aipos && out.has_aspos && out.has_delay);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(out.aipos_deg[i], in.aipos_deg[i], 1e-9);
    EXPECT_NEAR(out.aspos_deg[i], in.aspos_deg[i], 1e-9);
    EXPECT_NEAR(out.rist[i], in.rist[i], 1e-9);
    EXPECT_NEAR(out.rsol[i], in.rsol[i], 1e-9);
  }
  EXPECT_EQ(out.delay, 42U);
  EXPECT_EQ(out.ipoc, in.ipoc);
}

TEST(RsiProtocol, ParsesTheDriversShapeWithSpacesAndUnknownElements) {
  // The shape of FZI's parser test, with whitespace, a declaration and signals wired in a
  // context (GearTorque, ProgStatus) that the parser skips.
  const std::string text =
      "<?xml version=\"1.0\"?>\n<Rob TYPE=\"KUKA\">\n  <RIst X=\"1.0\" Y=\"2\" Z=\"3\" A=\"4\" "
      "B=\"5\" C=\"6\"/>\n  <AIPos A1=\"-1.5\" A2=\"-90\" A3=\"90\" A4=\"0\" A5=\"+2e1\" "
      "A6=\"0.0\" />\n  <GearTorque A1=\"1\" A2=\"2\"/><ProgStatus R=\"3\"/>\n  <Delay D=\"0\"/>"
      "\n  <IPOC> 77 </IPOC>\n</Rob>\n";
  RobPacket p;
  ASSERT_EQ(parse_rob(text, p), ParseError::none);
  EXPECT_TRUE(p.has_aipos);
  EXPECT_FALSE(p.has_aspos);
  EXPECT_DOUBLE_EQ(p.aipos_deg[0], -1.5);
  EXPECT_DOUBLE_EQ(p.aipos_deg[4], 20.0);
  EXPECT_EQ(p.ipoc, 77U);
}

TEST(RsiProtocol, SenRoundTripWithAndWithoutStop) {
  std::array<char, 512> buffer{};
  const Axes ak{0.5, -1.25, 3.0, 0.0, -0.0001, 89.9999};
  for (const bool stop : {false, true}) {
    const std::size_t n = write_sen(buffer, "KR210CTL", ak, 98765, stop);
    ASSERT_GT(n, 0U);
    const std::string_view text(buffer.data(), n);
    SenPacket p;
    ASSERT_EQ(parse_sen(text, p), ParseError::none) << text;
    EXPECT_STREQ(p.type.data(), "KR210CTL");
    EXPECT_TRUE(p.has_ak);
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_NEAR(p.ak_deg[i], ak[i], 0.5e-4);
    }
    EXPECT_EQ(p.ipoc, 98765U);
    EXPECT_EQ(p.stop, stop);
    EXPECT_EQ(text.find("<Stop>1</Stop>") != std::string_view::npos, stop);
  }
}

TEST(RsiProtocol, WriterRefusesWhatItCannotWrite) {
  std::array<char, 512> buffer{};
  Axes ak{};
  EXPECT_EQ(write_sen(std::span<char>(buffer.data(), 40), "KR210CTL", ak, 1, false), 0U);
  EXPECT_EQ(write_sen(buffer, "", ak, 1, false), 0U);
  EXPECT_EQ(write_sen(buffer, "bad\"type", ak, 1, false), 0U);
  EXPECT_EQ(write_sen(buffer, std::string(33, 'a'), ak, 1, false), 0U);
  ak[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(write_sen(buffer, "KR210CTL", ak, 1, false), 0U);
}

struct Bad {
  const char* text;
  ParseError expected;
};

TEST(RsiProtocol, RefusesMalformedPacketsNamingWhy) {
  const std::string aipos = "<AIPos A1=\"0\" A2=\"0\" A3=\"0\" A4=\"0\" A5=\"0\" A6=\"0\"/>";
  const std::vector<std::pair<std::string, ParseError>> cases = {
      {"", ParseError::empty},
      {"<Sen Type=\"x\"><IPOC>1</IPOC></Sen>", ParseError::bad_root},
      {"<Rob TYPE=\"KUKA\">" + aipos + "</Rob>", ParseError::missing_ipoc},
      {"<Rob TYPE=\"KUKA\">" + aipos + aipos + "<IPOC>1</IPOC></Rob>", ParseError::duplicate},
      {"<Rob TYPE=\"KUKA\"><AIPos A1=\"0\" A2=\"0\" A3=\"0\" A4=\"0\" "
       "A5=\"0\"/><IPOC>1</IPOC></Rob>",
       ParseError::missing_attribute},
      {"<Rob TYPE=\"KUKA\"><AIPos A1=\"1.0x\" A2=\"0\" A3=\"0\" A4=\"0\" A5=\"0\" A6=\"0\"/>"
       "<IPOC>1</IPOC></Rob>",
       ParseError::bad_number},
      {"<Rob TYPE=\"KUKA\"><AIPos A1=\"nan\" A2=\"0\" A3=\"0\" A4=\"0\" A5=\"0\" A6=\"0\"/>"
       "<IPOC>1</IPOC></Rob>",
       ParseError::bad_number},
      {"<Rob TYPE=\"KUKA\"><AIPos A1=\"1e999\" A2=\"0\" A3=\"0\" A4=\"0\" A5=\"0\" A6=\"0\"/>"
       "<IPOC>1</IPOC></Rob>",
       ParseError::bad_number},
      {"<Rob TYPE=\"KUKA\"><IPOC>-1</IPOC></Rob>", ParseError::bad_number},
      {"<Rob TYPE=\"KUKA\"><IPOC>99999999999999999999999</IPOC></Rob>", ParseError::bad_number},
      {"<Rob TYPE=\"KUKA\"><Delay/><IPOC>1</IPOC></Rob>", ParseError::missing_attribute},
      {"<Rob TYPE=\"KUKA\"><IPOC>1</IPOC>", ParseError::bad_root},
      {"<Rob TYPE=\"KUKA\"><IPOC>1</IPOC></Rob>junk", ParseError::trailing_data},
      {"<Rob TYPE=\"KUKA\"><IPOC>1</IPOC></Bob>", ParseError::bad_root},
      {"<Rob TYPE=\"KUKA\"><A><B/></A><IPOC>1</IPOC></Rob>", ParseError::bad_syntax},
      {"<Rob TYPE=KUKA><IPOC>1</IPOC></Rob>", ParseError::bad_syntax},
      {"<Rob TYPE=\"KUKA\" TYPE=\"KUKA\"><IPOC>1</IPOC></Rob>", ParseError::duplicate},
      {std::string(kMaxPacketBytes + 1, ' '), ParseError::too_long},
  };
  for (const auto& [text, expected] : cases) {
    RobPacket p;
    EXPECT_EQ(parse_rob(text, p), expected) << text.substr(0, 120);
  }
  std::string many = "<Rob TYPE=\"KUKA\">";
  for (int i = 0; i < kMaxElements + 2; ++i) {
    many += "<X/>";
  }
  many += "<IPOC>1</IPOC></Rob>";
  RobPacket p;
  EXPECT_EQ(parse_rob(many, p), ParseError::too_many);
}

TEST(RsiProtocol, EveryTruncationOfAValidPacketIsRefused) {
  std::array<char, 1024> buffer{};
  const std::size_t n = write_rob(buffer, sample_packet());
  for (std::size_t len = 0; len < n; ++len) {
    RobPacket p;
    EXPECT_NE(parse_rob(std::string_view(buffer.data(), len), p), ParseError::none) << len;
  }
}

TEST(RsiProtocol, RandomMutationsNeverCrashAndValidOnesStayFinite) {
  std::array<char, 1024> buffer{};
  const std::size_t n = write_rob(buffer, sample_packet());
  const std::string base(buffer.data(), n);
  std::mt19937 rng(28);
  const std::string alphabet = "<>/=\" 0123456789.-+eAIPOCRob";
  int refused = 0;
  for (int round = 0; round < 20000; ++round) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0:
          text[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          text.erase(at, 1 + rng() % 8);
          break;
        default:
          text.insert(at, 1, alphabet[rng() % alphabet.size()]);
          break;
      }
      if (text.empty()) {
        text = "<";
      }
    }
    RobPacket p;
    if (parse_rob(text, p) == ParseError::none) {
      for (std::size_t i = 0; i < 6; ++i) {
        ASSERT_TRUE(std::isfinite(p.aipos_deg[i]) && std::isfinite(p.aspos_deg[i]));
      }
    } else {
      ++refused;
    }
  }
  EXPECT_GT(refused, 10000);  // most mutations break the packet, and are seen to
}

TEST(RsiProtocol, ParseAndWriteDoNotAllocate) {
  std::array<char, 1024> buffer{};
  const std::size_t n = write_rob(buffer, sample_packet());
  const std::string text(buffer.data(), n);
  const std::string bad = text.substr(0, n / 2);
  std::array<char, 512> out{};
  RobPacket p;
  SenPacket s;
  std::size_t total = 0;
  const testing::AllocGuard guard;
  for (int i = 0; i < 100; ++i) {
    total += parse_rob(text, p) == ParseError::none ? 1 : 0;
    total += parse_rob(bad, p) == ParseError::none ? 1 : 0;
    const std::size_t m = write_sen(out, "KR210CTL", p.aipos_deg, p.ipoc, false);
    total += parse_sen(std::string_view(out.data(), m), s) == ParseError::none ? 1 : 0;
  }
  EXPECT_EQ(guard.allocations(), 0U);
  EXPECT_EQ(total, 200U);
}

}  // namespace
}  // namespace kr210::rsi
