// Segmented SDO: the frame codec both ways, the client transfer against the drive emulator's
// server (sans-I/O, frames handed across by the test), the blocking SdoClient over a link that
// loses and corrupts frames, the emulator's identity, access rights and error history, and the
// EMCY / SDO abort name tables.
#include "kr210/can_backend/sdo.hpp"
#include "kr210/can_backend/drive_emulator.hpp"
#include "kr210/can_backend/error_names.hpp"
#include "kr210/can_backend/sdo_client.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <deque>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "alloc_guard.hpp"

using namespace kr210::can_backend;
using namespace std::chrono_literals;
using Progress = sdo::ClientTransfer::Progress;
using canopen::NodeId;
using canopen::SdoAbort;
using canopen::Status;

namespace {

// ---- codec -------------------------------------------------------------------------------------

TEST(SdoCodec, SegmentedUploadFramesHaveTheCia301Layout) {
  Frame f;
  sdo::SdoFrame r;
  r.command = sdo::Command::initiate_upload_response;
  r.node = 3;
  r.index = 0x1008;
  r.sub = 0;
  r.size_indicated = true;
  r.size = 40;
  ASSERT_EQ(sdo::encode_response(r, f), Status::ok);
  EXPECT_EQ(f.id, 0x583u);
  EXPECT_EQ(f.len, 8);
  // scs 2, e = 0, s = 1; multiplexer 08 10 00; size 40 little-endian.
  const std::array<std::uint8_t, 8> want{0x41, 0x08, 0x10, 0x00, 40, 0, 0, 0};
  EXPECT_TRUE(std::equal(want.begin(), want.end(), f.data.begin()));

  sdo::SdoFrame seg;
  seg.command = sdo::Command::upload_segment;
  seg.node = 3;
  seg.toggle = true;
  seg.last = true;
  seg.length = 5;
  seg.data = {'a', 'b', 'c', 'd', 'e', 0, 0};
  ASSERT_EQ(sdo::encode_response(seg, f), Status::ok);
  // scs 0, t = 1, n = 2 (bytes without data), c = 1: 0001 0101.
  EXPECT_EQ(f.data[0], 0x15);
  EXPECT_EQ(f.data[1], 'a');
  EXPECT_EQ(f.data[5], 'e');
  EXPECT_EQ(f.data[6], 0);

  sdo::SdoFrame req;
  req.command = sdo::Command::upload_segment_request;
  req.node = 3;
  req.toggle = true;
  ASSERT_EQ(sdo::encode_request(req, f), Status::ok);
  EXPECT_EQ(f.id, 0x603u);
  EXPECT_EQ(f.data[0], 0x70);  // ccs 3, t = 1
}

TEST(SdoCodec, SegmentedDownloadFramesHaveTheCia301Layout) {
  Frame f;
  sdo::SdoFrame r;
  r.command = sdo::Command::initiate_download;
  r.node = 1;
  r.index = 0x2004;
  r.size_indicated = true;
  r.size = 9;
  ASSERT_EQ(sdo::encode_request(r, f), Status::ok);
  EXPECT_EQ(f.data[0], 0x21);  // ccs 1, e = 0, s = 1
  EXPECT_EQ(f.data[4], 9);
  sdo::SdoFrame seg;
  seg.command = sdo::Command::download_segment;
  seg.node = 1;
  seg.length = 7;
  ASSERT_EQ(sdo::encode_request(seg, f), Status::ok);
  EXPECT_EQ(f.data[0], 0x00);  // ccs 0, t = 0, n = 0, c = 0
  sdo::SdoFrame resp;
  resp.command = sdo::Command::download_segment_response;
  resp.node = 1;
  resp.toggle = true;
  ASSERT_EQ(sdo::encode_response(resp, f), Status::ok);
  EXPECT_EQ(f.data[0], 0x30);  // scs 1, t = 1
}

TEST(SdoCodec, EveryFrameRoundTrips) {
  std::mt19937 rng(18);
  const sdo::Command client[] = {sdo::Command::initiate_upload, sdo::Command::initiate_download,
                                 sdo::Command::upload_segment_request,
                                 sdo::Command::download_segment, sdo::Command::abort};
  const sdo::Command server[] = {
      sdo::Command::initiate_upload_response, sdo::Command::initiate_download_response,
      sdo::Command::upload_segment, sdo::Command::download_segment_response, sdo::Command::abort};
  for (int i = 0; i < 2000; ++i) {
    const bool request = (i & 1) == 0;
    sdo::SdoFrame in;
    in.command = request ? client[rng() % 5] : server[rng() % 5];
    in.node = static_cast<NodeId>(1 + rng() % 127);
    const bool has_mux = in.command == sdo::Command::initiate_upload ||
                         in.command == sdo::Command::initiate_download ||
                         in.command == sdo::Command::initiate_upload_response ||
                         in.command == sdo::Command::initiate_download_response ||
                         in.command == sdo::Command::abort;
    if (has_mux) {
      in.index = static_cast<std::uint16_t>(rng());
      in.sub = static_cast<std::uint8_t>(rng());
    }
    const bool initiate_data = in.command == sdo::Command::initiate_download ||
                               in.command == sdo::Command::initiate_upload_response;
    const bool segment =
        in.command == sdo::Command::upload_segment || in.command == sdo::Command::download_segment;
    if (initiate_data) {
      in.expedited = (rng() & 1) != 0;
      in.size_indicated = true;
      if (in.expedited) {
        in.length = static_cast<std::uint8_t>(1 + rng() % 4);
        in.size = in.length;
        for (int b = 0; b < in.length; ++b) {
          in.data[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(rng());
        }
      } else {
        in.size = static_cast<std::uint32_t>(rng());
      }
    }
    if (segment) {
      in.length = static_cast<std::uint8_t>(rng() % 8);
      in.last = (rng() & 1) != 0;
      for (int b = 0; b < in.length; ++b) {
        in.data[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(rng());
      }
    }
    if (segment || in.command == sdo::Command::upload_segment_request ||
        in.command == sdo::Command::download_segment_response) {
      in.toggle = (rng() & 1) != 0;
    }
    if (in.command == sdo::Command::abort) {
      in.abort_code = static_cast<std::uint32_t>(rng());
    }
    Frame f;
    ASSERT_EQ(request ? sdo::encode_request(in, f) : sdo::encode_response(in, f), Status::ok);
    sdo::SdoFrame out;
    ASSERT_EQ(request ? sdo::decode_request(f, out) : sdo::decode_response(f, out), Status::ok);
    EXPECT_EQ(out.command, in.command);
    EXPECT_EQ(out.node, in.node);
    if (has_mux) {
      EXPECT_EQ(out.index, in.index);
      EXPECT_EQ(out.sub, in.sub);
    }
    EXPECT_EQ(out.toggle, in.toggle) << i;
    if (segment || (initiate_data && in.expedited)) {
      ASSERT_EQ(out.length, in.length) << i;
      EXPECT_TRUE(std::equal(in.data.begin(), in.data.begin() + in.length, out.data.begin()));
    }
    if (segment) {
      EXPECT_EQ(out.last, in.last);
    }
    if (initiate_data) {
      EXPECT_EQ(out.expedited, in.expedited);
      EXPECT_EQ(out.size, in.size);
    }
    if (in.command == sdo::Command::abort) {
      EXPECT_EQ(out.abort_code, in.abort_code);
    }
  }
}

TEST(SdoCodec, RandomFramesNeverBreakTheDecoders) {
  std::mt19937 rng(1003);
  for (int i = 0; i < 20000; ++i) {
    Frame f;
    f.id = (rng() & 1) != 0 ? 0x580u + rng() % 130 : 0x600u + rng() % 130;
    f.len = static_cast<std::uint8_t>(rng() % 9);
    for (auto& b : f.data) {
      b = static_cast<std::uint8_t>(rng());
    }
    sdo::SdoFrame out;
    const Status a = sdo::decode_request(f, out);
    const Status b = sdo::decode_response(f, out);
    if (a == Status::ok || b == Status::ok) {
      EXPECT_EQ(f.len, 8);
      EXPECT_LE(out.length, 7);
    }
  }
}

TEST(SdoCodec, ServerCommandsAreNotClientRequests) {
  sdo::SdoFrame r;
  r.command = sdo::Command::upload_segment;
  r.node = 1;
  Frame f;
  EXPECT_EQ(sdo::encode_request(r, f), Status::bad_command);
  r.command = sdo::Command::initiate_upload;
  EXPECT_EQ(sdo::encode_response(r, f), Status::bad_command);
  r.node = 0;
  EXPECT_EQ(sdo::encode_request(r, f), Status::bad_node);
}

// ---- client transfer against the emulator ------------------------------------------------------

DriveEmulatorConfig drive_config(NodeId node = 4) {
  DriveEmulatorConfig c;
  c.node = node;
  c.heartbeat_ms = 0;
  return c;
}

// The master's side of one transfer with the drive, frames handed across directly. `tamper` may
// change a response before the client sees it.
struct Wire {
  DriveEmulator drive;
  Duration now{1ms};
  std::vector<Frame> sent_by_drive;

  explicit Wire(const DriveEmulatorConfig& c) : drive(c) {
    std::array<Frame, 8> buf;
    (void)drive.poll(now, buf);  // boot-up
  }

  std::vector<Frame> exchange(const Frame& request) {
    drive.on_frame(request, now);
    now += 1ms;
    std::vector<Frame> got;
    std::array<Frame, 8> buf;
    for (std::size_t n = drive.poll(now, buf); n > 0; n = drive.poll(now, buf)) {
      got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    }
    sent_by_drive.insert(sent_by_drive.end(), got.begin(), got.end());
    return got;
  }

  template <typename Tamper>
  Progress run(sdo::ClientTransfer& t, Tamper tamper, int* frames = nullptr) {
    Frame request = t.first_request();
    for (int step = 0; step < 200; ++step) {
      std::vector<Frame> answers = exchange(request);
      if (frames != nullptr) {
        *frames += 1;
      }
      bool sent = false;
      for (Frame& a : answers) {
        tamper(a);
        Frame next;
        const Progress p = t.on_response(a, next);
        if (p == Progress::send) {
          request = next;
          sent = true;
          break;
        }
        if (p == Progress::aborted && t.aborted_by_client()) {
          (void)exchange(next);
          return p;
        }
        if (p != Progress::ignored) {
          return p;
        }
      }
      if (!sent) {
        return Progress::ignored;  // no answer: a timeout for a real client
      }
    }
    return Progress::ignored;
  }
  Progress run(sdo::ClientTransfer& t, int* frames = nullptr) {
    return run(
        t, [](Frame&) {}, frames);
  }
};

std::string as_string(const std::array<std::uint8_t, 256>& buf, std::size_t n) {
  return {reinterpret_cast<const char*>(buf.data()), n};
}

TEST(SdoTransfer, AFortyByteDeviceNameReadsThroughSegments) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = "KR210 axis drive 4, 40 bytes of name ok!";
  ASSERT_EQ(c.identity.device_name.size(), 40u);
  Wire w(c);
  std::array<std::uint8_t, 256> buf{};
  auto t = sdo::ClientTransfer::upload(4, 0x1008, 0, buf);
  int frames = 0;
  ASSERT_EQ(w.run(t, &frames), Progress::done);
  EXPECT_TRUE(t.segmented());
  EXPECT_EQ(t.announced_size(), 40u);
  EXPECT_EQ(as_string(buf, t.transferred()), c.identity.device_name);
  EXPECT_EQ(frames, 1 + 6);  // initiate + ceil(40 / 7) segments
}

TEST(SdoTransfer, EveryNameLengthFrom0To128RoundTrips) {
  for (std::size_t len = 0; len <= od::kMaxStringBytes; ++len) {
    Wire w(drive_config());
    std::string text;
    for (std::size_t i = 0; i < len; ++i) {
      text.push_back(static_cast<char>('A' + i % 26));
    }
    auto down = sdo::ClientTransfer::download(
        4, od::kVendorUserTag, 0,
        std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()), len));
    ASSERT_EQ(w.run(down), Progress::done) << len;
    EXPECT_EQ(w.drive.dictionary().find_string(od::kVendorUserTag, 0)->view(), text);
    std::array<std::uint8_t, 256> buf{};
    auto up = sdo::ClientTransfer::upload(4, od::kVendorUserTag, 0, buf);
    ASSERT_EQ(w.run(up), Progress::done) << len;
    EXPECT_EQ(as_string(buf, up.transferred()), text) << len;
    EXPECT_EQ(up.segmented(), len == 0 || len > 4) << len;
  }
}

TEST(SdoTransfer, NumericObjectsStayExpedited) {
  Wire w(drive_config());
  std::array<std::uint8_t, 256> buf{};
  auto t = sdo::ClientTransfer::upload(4, 0x1018, 2, buf);
  ASSERT_EQ(w.run(t), Progress::done);
  EXPECT_FALSE(t.segmented());
  ASSERT_EQ(t.transferred(), 4u);
  EXPECT_EQ(load_le<std::uint32_t>(buf.data()), DriveIdentity{}.product_code);
  // A numeric object written segmented is checked as an expedited write is.
  const std::uint8_t five[5] = {1, 2, 3, 4, 5};
  auto d = sdo::ClientTransfer::download(4, od::kVendorCurrentLimit, 0, five);
  ASSERT_EQ(w.run(d), Progress::aborted);
  EXPECT_EQ(d.abort_code(), static_cast<std::uint32_t>(SdoAbort::length_too_high));
}

TEST(SdoTransfer, AToggleErrorAbortsWith05030000) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = std::string(30, 'x');
  Wire w(c);
  std::array<std::uint8_t, 256> buf{};
  auto t = sdo::ClientTransfer::upload(4, 0x1008, 0, buf);
  int seen = 0;
  const Progress p = w.run(t, [&seen](Frame& f) {
    if (++seen == 3) {
      f.data[0] ^= 0x10;  // the second segment comes with the first one's toggle
    }
  });
  ASSERT_EQ(p, Progress::aborted);
  EXPECT_TRUE(t.aborted_by_client());
  EXPECT_EQ(t.abort_code(), 0x05030000u);
  // The server was told and is free for the next transfer.
  auto again = sdo::ClientTransfer::upload(4, 0x1008, 0, buf);
  ASSERT_EQ(w.run(again), Progress::done);
  EXPECT_EQ(again.transferred(), 30u);
}

TEST(SdoTransfer, TheServerChecksTheClientsToggleToo) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = std::string(30, 'y');
  Wire w(c);
  std::array<std::uint8_t, 256> buf{};
  auto t = sdo::ClientTransfer::upload(4, 0x1008, 0, buf);
  ASSERT_FALSE(w.exchange(t.first_request()).empty());
  sdo::SdoFrame bad;
  bad.command = sdo::Command::upload_segment_request;
  bad.node = 4;
  bad.toggle = true;  // the first segment must have toggle 0
  Frame f;
  ASSERT_EQ(sdo::encode_request(bad, f), Status::ok);
  const std::vector<Frame> got = w.exchange(f);
  ASSERT_EQ(got.size(), 1u);
  sdo::SdoFrame r;
  ASSERT_EQ(sdo::decode_response(got[0], r), Status::ok);
  ASSERT_EQ(r.command, sdo::Command::abort);
  EXPECT_EQ(r.abort_code, 0x05030000u);
  EXPECT_EQ(r.index, 0x1008);
}

TEST(SdoTransfer, AnObjectLargerThanTheBufferAbortsOutOfMemory) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = std::string(40, 'n');
  Wire w(c);
  std::array<std::uint8_t, 16> small{};
  auto t = sdo::ClientTransfer::upload(4, 0x1008, 0, small);
  ASSERT_EQ(w.run(t), Progress::aborted);
  EXPECT_TRUE(t.aborted_by_client());
  EXPECT_EQ(t.abort_code(), 0x05040005u);
}

TEST(SdoTransfer, AccessRightsAbortWithTheirCodes) {
  Wire w(drive_config());
  std::array<std::uint8_t, 256> buf{};
  struct Case {
    bool upload;
    std::uint16_t index;
    std::uint8_t sub;
    std::vector<std::uint8_t> data;
    SdoAbort want;
  };
  const std::vector<Case> cases{
      {false, od::kVendorDcLink, 0, {1, 2}, SdoAbort::read_only},
      {false, od::kVendorFirmwareBuild, 0, {1, 2, 3, 4}, SdoAbort::read_only},
      {false, 0x1008, 0, std::vector<std::uint8_t>(20, 'z'), SdoAbort::read_only},
      {false, 0x1018, 1, {1, 2, 3, 4}, SdoAbort::read_only},
      {true, od::kVendorCommand, 0, {}, SdoAbort::write_only},
      {true, 0x2FFF, 0, {}, SdoAbort::no_object},
      {true, 0x1018, 9, {}, SdoAbort::no_subindex},
      {false, od::kVendorCurrentLimit, 0, {0x51, 0xC3, 0x00, 0x00}, SdoAbort::value_range},
      {false, od::kVendorCurrentLimit, 0, {1, 2}, SdoAbort::length_mismatch},
      {false, 0x1003, 0, {3}, SdoAbort::value_range},
  };
  for (const Case& k : cases) {
    auto t = k.upload ? sdo::ClientTransfer::upload(4, k.index, k.sub, buf)
                      : sdo::ClientTransfer::download(4, k.index, k.sub, k.data);
    ASSERT_EQ(w.run(t), Progress::aborted) << std::hex << k.index;
    EXPECT_FALSE(t.aborted_by_client());
    EXPECT_EQ(t.abort_code(), static_cast<std::uint32_t>(k.want))
        << std::hex << k.index << ":" << int{k.sub} << " " << names::sdo_abort_name(t.abort_code());
  }
  // The rw vendor object takes a value in range, and the wo one a write.
  const std::uint8_t limit[4] = {0x20, 0x4E, 0, 0};  // 20000 mA
  auto ok = sdo::ClientTransfer::download(4, od::kVendorCurrentLimit, 0, limit);
  ASSERT_EQ(w.run(ok), Progress::done);
  EXPECT_EQ(w.drive.dictionary().get(od::kVendorCurrentLimit, 0), 20000u);
  auto cmd = sdo::ClientTransfer::download(4, od::kVendorCommand, 0, limit);
  EXPECT_EQ(w.run(cmd), Progress::done);
}

TEST(SdoTransfer, ABlockTransferIsRefusedWithAnAbort) {
  Wire w(drive_config());
  Frame f;
  f.id = 0x604;
  f.len = 8;
  f.data = {};
  f.data[0] = 0xA4;  // ccs 5: block upload initiate
  f.data[1] = 0x08;
  f.data[2] = 0x10;
  const std::vector<Frame> got = w.exchange(f);
  ASSERT_EQ(got.size(), 1u);
  sdo::SdoFrame r;
  ASSERT_EQ(sdo::decode_response(got[0], r), Status::ok);
  ASSERT_EQ(r.command, sdo::Command::abort);
  EXPECT_EQ(r.abort_code, 0x05040001u);
  EXPECT_EQ(r.index, 0x1008);
}

TEST(SdoTransfer, ClientAndServerStepsDoNotAllocate) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = std::string(40, 'q');
  DriveEmulator drive(c);
  std::array<Frame, 8> out;
  Duration now{1ms};
  (void)drive.poll(now, out);
  std::array<std::uint8_t, 64> buf{};
  kr210::testing::AllocGuard guard;
  auto t = sdo::ClientTransfer::upload(4, 0x1008, 0, buf);
  Frame request = t.first_request();
  Progress p = Progress::send;
  while (p == Progress::send) {
    drive.on_frame(request, now);
    now += 1ms;
    const std::size_t n = drive.poll(now, out);
    ASSERT_EQ(n, 1u);
    p = t.on_response(out[0], request);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(p, Progress::done);
  EXPECT_EQ(t.transferred(), 40u);
}

// ---- the blocking client over a lossy link -----------------------------------------------------

// A link to an emulated drive that loses or corrupts the drive's answers, seeded.
class LossyLink final : public SdoLink {
 public:
  LossyLink(const DriveEmulatorConfig& c, double lose, double corrupt, std::uint32_t seed)
      : drive_(c), lose_(lose), corrupt_(corrupt), rng_(seed) {
    std::array<Frame, 8> buf;
    (void)drive_.poll(now_, buf);
  }
  void send(const Frame& f) override {
    ++sent;
    drive_.on_frame(f, now_);
    now_ += 1ms;
    std::array<Frame, 8> buf;
    for (std::size_t n = drive_.poll(now_, buf); n > 0; n = drive_.poll(now_, buf)) {
      for (std::size_t i = 0; i < n; ++i) {
        Frame a = buf[i];
        if (std::uniform_real_distribution<double>(0, 1)(rng_) < lose_) {
          continue;
        }
        if (std::uniform_real_distribution<double>(0, 1)(rng_) < corrupt_) {
          a.data[rng_() % 8] ^= static_cast<std::uint8_t>(1u << (rng_() % 8));
        }
        queue_.push_back(a);
      }
    }
  }
  std::optional<Frame> receive_sdo(NodeId, std::chrono::steady_clock::time_point) override {
    if (queue_.empty()) {
      return std::nullopt;  // the deadline passes at once: nothing more will come
    }
    Frame f = queue_.front();
    queue_.pop_front();
    return f;
  }
  DriveEmulator& drive() { return drive_; }
  int sent = 0;

 private:
  DriveEmulator drive_;
  double lose_;
  double corrupt_;
  std::mt19937 rng_;
  Duration now_{1ms};
  std::deque<Frame> queue_;
};

TEST(SdoClient, RetriesLostAnswersWithinItsBound) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = "a name that takes several segments to read";
  int ok = 0;
  for (std::uint32_t seed = 1; seed <= 50; ++seed) {
    LossyLink link(c, 0.1, 0.0, seed);
    SdoClient client(link, {1ms, 8, 1024});
    const SdoResult r = client.try_upload(4, 0x1008, 0);
    if (r.ok) {
      ++ok;
      EXPECT_EQ(std::string(r.data.begin(), r.data.end()), c.identity.device_name);
    }
    EXPECT_LE(r.attempts, 8);
  }
  EXPECT_GE(ok, 45) << "8 attempts through 10 % loss read a 43-byte name nearly always";
}

TEST(SdoClient, ExhaustedRetriesSayWhatAndHowOften) {
  DriveEmulatorConfig c = drive_config();
  LossyLink link(c, 1.0, 0.0, 1);  // every answer lost
  SdoClient client(link, {20ms, 3, 1024});
  try {
    (void)client.read_string(4, 0x1008, 0);
    FAIL() << "read a name from a drive that never answers";
  } catch (const SdoError& e) {
    EXPECT_TRUE(e.timed_out());
    EXPECT_EQ(e.attempts, 3);
    EXPECT_STREQ(e.what(),
                 "node 4 does not answer: no SDO response to the read of 0x1008:00 within 20 ms "
                 "(3 attempts)");
  }
  // Each attempt sends its request and, at its timeout, an abort for the server.
  EXPECT_EQ(link.sent, 6);
}

TEST(SdoClient, AnAbortIsReportedByName) {
  LossyLink link(drive_config(), 0.0, 0.0, 1);
  SdoClient client(link, {20ms, 2, 1024});
  try {
    client.write_u32(4, od::kVendorDcLink, 0, 2, 1);
    FAIL() << "wrote a read-only object";
  } catch (const SdoError& e) {
    EXPECT_EQ(e.abort_code, 0x06010002u);
    EXPECT_STREQ(e.what(),
                 "node 4: SDO write of 0x2001:00 aborted with 0x06010002 (attempt to write a "
                 "read-only object) (2 attempts)");
  }
}

TEST(SdoClient, CorruptedAnswersAreRetriedOrReportedNeverAcceptedAsAnotherLength) {
  DriveEmulatorConfig c = drive_config();
  c.identity.device_name = std::string(40, 'k');
  int ok = 0;
  for (std::uint32_t seed = 1; seed <= 40; ++seed) {
    LossyLink link(c, 0.0, 0.05, seed);
    SdoClient client(link, {1ms, 6, 1024});
    const SdoResult r = client.try_upload(4, 0x1008, 0);
    if (r.ok && r.data.size() == 40) {
      ++ok;
    }
    // A corrupted length bit is caught by the announced size (or a toggle error): what comes back
    // complete is never of another length.
    if (r.ok) {
      EXPECT_EQ(r.data.size(), 40u) << "seed " << seed;
    }
  }
  EXPECT_GE(ok, 30);
}

// ---- emulator identity and error history -------------------------------------------------------

TEST(DriveEmulatorIdentity, ObjectsComeFromTheConfiguration) {
  DriveEmulatorConfig c = drive_config(9);
  c.identity.vendor_id = 0x11;
  c.identity.product_code = 0x22;
  c.identity.revision = 0x33;
  c.identity.supported_modes = (1u << 7) | (1u << 5);
  DriveEmulator d(c);
  const od::ObjectDictionary& o = d.dictionary();
  EXPECT_EQ(o.get(0x1018, 0), 4u);
  EXPECT_EQ(o.get(0x1018, 1), 0x11u);
  EXPECT_EQ(o.get(0x1018, 2), 0x22u);
  EXPECT_EQ(o.get(0x1018, 3), 0x33u);
  EXPECT_EQ(o.get(0x1018, 4), 0x20260009u);  // default serial: per node
  EXPECT_EQ(o.get(0x6502, 0), 0xA0u);
  EXPECT_EQ(o.find_string(0x1008, 0)->view(), c.identity.device_name);
  EXPECT_EQ(o.find_string(0x1009, 0)->view(), c.identity.hardware_version);
  EXPECT_EQ(o.find_string(0x100A, 0)->view(), c.identity.software_version);
  c.identity.device_name = std::string(od::kMaxStringBytes + 1, 'x');
  EXPECT_THROW(DriveEmulator{c}, std::invalid_argument);
}

TEST(DriveEmulatorIdentity, EveryEmcyGoesIntoTheErrorHistoryNewestFirst) {
  DriveEmulatorConfig c = drive_config();
  c.faults.fault_error_code = 0x3210;
  Wire w(c);
  w.drive.inject_fault(w.now);
  const od::ObjectDictionary& o = w.drive.dictionary();
  EXPECT_EQ(o.get(0x1003, 0), 1u);
  EXPECT_EQ(o.get(0x1003, 1), 0x3210u);
  // Writing 0 clears it.
  const std::uint8_t zero[1] = {0};
  auto t = sdo::ClientTransfer::download(4, 0x1003, 0, zero);
  ASSERT_EQ(w.run(t), Progress::done);
  EXPECT_EQ(o.get(0x1003, 0), 0u);
  EXPECT_EQ(o.get(0x1003, 1), 0u);
}

// ---- names -------------------------------------------------------------------------------------

TEST(ErrorNames, EmcyCodesOfCia301And402HaveTheirNames) {
  EXPECT_STREQ(names::emcy_name(0x0000), "error reset or no error");
  EXPECT_STREQ(names::emcy_name(0x2310), "continuous over-current");
  EXPECT_STREQ(names::emcy_name(0x3210), "DC link over-voltage");
  EXPECT_STREQ(names::emcy_name(0x3220), "DC link under-voltage");
  EXPECT_STREQ(names::emcy_name(0x4310), "excess temperature drive");
  EXPECT_STREQ(names::emcy_name(0x7305), "incremental sensor 1 fault");
  EXPECT_STREQ(names::emcy_name(0x8130), "life guard error or heartbeat error");
  EXPECT_STREQ(names::emcy_name(0x8611), "following error");
  EXPECT_STREQ(names::emcy_name(0xFF42), "device specific");
  EXPECT_EQ(names::describe_emcy(0x3210), "0x3210 (DC link over-voltage)");
}

TEST(ErrorNames, AnUnlistedCodeGetsItsClassName) {
  EXPECT_STREQ(names::emcy_name(0x2399), "current, device output side");
  EXPECT_FALSE(names::emcy_code_known(0x2399));
  EXPECT_STREQ(names::emcy_name(0x4999), "temperature");
  EXPECT_STREQ(names::emcy_name(0x8613), "positioning controller");
  EXPECT_STREQ(names::emcy_name(0x0042), "unknown error code");
  EXPECT_STREQ(names::emcy_name(0xB000), "unknown error code");
}

TEST(ErrorNames, EverySdoAbortCodeOfCia301HasItsName) {
  EXPECT_EQ(names::describe_sdo_abort(0x06010002),
            "0x06010002 (attempt to write a read-only object)");
  EXPECT_STREQ(names::sdo_abort_name(0x05030000), "toggle bit not alternated");
  EXPECT_STREQ(names::sdo_abort_name(0x05040000), "SDO protocol timed out");
  EXPECT_STREQ(names::sdo_abort_name(0x06020000), "object does not exist in the object dictionary");
  EXPECT_STREQ(names::sdo_abort_name(0x08000022),
               "data cannot be transferred or stored to the application because of the present "
               "device state");
  EXPECT_STREQ(names::sdo_abort_name(0x12345678), "unknown abort code");
  // Every code the codec knows has a name of its own.
  for (const SdoAbort a : {SdoAbort::toggle_bit,         SdoAbort::timeout,
                           SdoAbort::bad_command,        SdoAbort::out_of_memory,
                           SdoAbort::unsupported_access, SdoAbort::write_only,
                           SdoAbort::read_only,          SdoAbort::no_object,
                           SdoAbort::cannot_map,         SdoAbort::pdo_too_long,
                           SdoAbort::incompatible,       SdoAbort::hardware,
                           SdoAbort::length_mismatch,    SdoAbort::length_too_high,
                           SdoAbort::length_too_low,     SdoAbort::no_subindex,
                           SdoAbort::value_range,        SdoAbort::value_too_high,
                           SdoAbort::value_too_low,      SdoAbort::general,
                           SdoAbort::cannot_store,       SdoAbort::device_state}) {
    EXPECT_TRUE(names::sdo_abort_known(static_cast<std::uint32_t>(a)))
        << std::hex << static_cast<std::uint32_t>(a);
  }
}

TEST(ErrorNames, TablesAreSortedUniqueAndNamed) {
  std::set<std::string> seen;
  std::uint32_t last = 0;
  bool first = true;
  for (const auto& e : names::sdo_abort_table()) {
    EXPECT_TRUE(first || e.code > last);
    EXPECT_GT(std::string(e.name).size(), 3u);
    EXPECT_TRUE(seen.insert(e.name).second) << e.name;
    last = e.code;
    first = false;
  }
  EXPECT_GE(names::sdo_abort_table().size(), 30u);
  EXPECT_GE(names::emcy_table().size(), 100u);
  for (const auto& e : names::emcy_table()) {
    EXPECT_STREQ(names::emcy_name(e.code), e.name) << std::hex << e.code;
  }
}

TEST(ErrorNames, LookupsDoNotAllocate) {
  kr210::testing::AllocGuard guard;
  std::size_t total = 0;
  for (std::uint32_t code = 0; code <= 0xFFFF; code += 7) {
    total += std::strlen(names::emcy_name(static_cast<std::uint16_t>(code)));
  }
  total += std::strlen(names::sdo_abort_name(0x06010002));
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_GT(total, 0u);
}

}  // namespace
