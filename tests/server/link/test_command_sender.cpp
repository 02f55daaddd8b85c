// CommandSender without sockets: sends, resends and outcomes against a fake clock.
#include <gtest/gtest.h>

#include <vector>

#include "server/link/mavlink/command_sender.hpp"
#include "tests/server/link/recording_wire.hpp"

namespace agv {
namespace {

namespace ml = mavlink;

using Wire = test::RecordingWire<ml::CommandLong, CommandSender::Send>;

ml::CommandLong arm_command() {
  ml::CommandLong c;
  c.command = 400;
  c.param[0] = 1.0F;
  return c;
}

ml::CommandAck ack_of(std::uint16_t command, std::uint8_t result) {
  ml::CommandAck a;
  a.command = command;
  a.result = result;
  return a;
}

TEST(CommandSender, FirstSendAtTheFirstPollAddressedWithConfirmationZero) {
  CommandSender s({1.0, 3});
  Wire w;
  EXPECT_FALSE(s.active());
  s.start(arm_command());
  EXPECT_TRUE(s.active());
  EXPECT_EQ(s.attempts(), 0);
  EXPECT_TRUE(w.sent.empty());  // start alone sends nothing
  EXPECT_FALSE(s.poll(5.0, {7, 1}, w.out()));
  ASSERT_EQ(w.sent.size(), 1U);
  EXPECT_EQ(w.sent[0].command, 400);
  EXPECT_EQ(w.sent[0].target_system, 7);
  EXPECT_EQ(w.sent[0].target_component, 1);
  EXPECT_EQ(w.sent[0].confirmation, 0);
  EXPECT_EQ(w.sent[0].param[0], 1.0F);
  EXPECT_EQ(s.attempts(), 1);
}

TEST(CommandSender, ResendsEveryTimeoutThenTimesOutAfterOnePlusRetries) {
  CommandSender s({1.0, 3});
  Wire w;
  s.start(arm_command());
  double t = 0;
  for (; t < 10.0 && s.active(); t += 0.02) {
    if (auto done = s.poll(t, {1, 1}, w.out())) {
      EXPECT_EQ(done->outcome, CommandSender::Outcome::timed_out);
      EXPECT_EQ(done->attempts, 4);
      EXPECT_EQ(done->text(), "timed out: no COMMAND_ACK after 4 attempts");
      break;
    }
  }
  EXPECT_FALSE(s.active());
  ASSERT_EQ(w.sent.size(), 4U);
  for (std::size_t i = 0; i < w.sent.size(); ++i) EXPECT_EQ(w.sent[i].confirmation, i);
  EXPECT_NEAR(t, 4.0, 0.03);  // the fourth send's timeout, not earlier
  EXPECT_FALSE(s.poll(t + 5, {1, 1}, w.out()));
  EXPECT_EQ(w.sent.size(), 4U);
}

TEST(CommandSender, NoResendBeforeTheTimeout) {
  CommandSender s({0.5, 1});
  Wire w;
  s.start(arm_command());
  EXPECT_FALSE(s.poll(1.0, {1, 1}, w.out()));
  EXPECT_FALSE(s.poll(1.49, {1, 1}, w.out()));
  EXPECT_EQ(w.sent.size(), 1U);
  EXPECT_FALSE(s.poll(1.5, {1, 1}, w.out()));
  EXPECT_EQ(w.sent.size(), 2U);
  const auto done = s.poll(2.0, {1, 1}, w.out());
  ASSERT_TRUE(done);
  EXPECT_EQ(done->attempts, 2);
}

TEST(CommandSender, AcceptedAckCompletes) {
  CommandSender s;
  Wire w;
  s.start(arm_command());
  (void)s.poll(0, {1, 1}, w.out());
  EXPECT_TRUE(s.awaits(ack_of(400, 0)));
  const auto done = s.on_ack(ack_of(400, 0), 0.1);
  ASSERT_TRUE(done);
  EXPECT_TRUE(done->accepted());
  EXPECT_EQ(done->text(), "accepted");
  EXPECT_FALSE(s.active());
  EXPECT_FALSE(s.poll(5, {1, 1}, w.out()));
  EXPECT_EQ(w.sent.size(), 1U);
}

TEST(CommandSender, RefusedAckCompletesWithItsResult) {
  CommandSender s;
  Wire w;
  s.start(arm_command());
  (void)s.poll(0, {1, 1}, w.out());
  const auto done = s.on_ack(ack_of(400, 2), 0.1);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->outcome, CommandSender::Outcome::refused);
  EXPECT_EQ(done->result, 2);
  EXPECT_EQ(done->text(), "refused: MAV_RESULT_DENIED (2)");
  EXPECT_EQ(mav_result_text(42), "MAV_RESULT_? (42)");
}

TEST(CommandSender, InProgressWaitsOneMoreTimeoutWithoutResending) {
  CommandSender s({1.0, 0});
  Wire w;
  s.start(arm_command());
  (void)s.poll(0, {1, 1}, w.out());
  EXPECT_FALSE(s.on_ack(ack_of(400, mav_result::kInProgress), 0.9));
  EXPECT_TRUE(s.active());
  EXPECT_FALSE(s.poll(1.5, {1, 1}, w.out()));  // would have timed out at 1.0 without it
  EXPECT_EQ(w.sent.size(), 1U);
  const auto done = s.poll(1.9, {1, 1}, w.out());
  ASSERT_TRUE(done);
  EXPECT_EQ(done->outcome, CommandSender::Outcome::timed_out);
  EXPECT_EQ(done->attempts, 1);
}

TEST(CommandSender, AckOfAnotherCommandOrWhileIdleIsIgnored) {
  CommandSender s;
  Wire w;
  EXPECT_FALSE(s.awaits(ack_of(400, 0)));
  EXPECT_FALSE(s.on_ack(ack_of(400, 0), 0));
  s.start(arm_command());
  (void)s.poll(0, {1, 1}, w.out());
  EXPECT_FALSE(s.awaits(ack_of(176, 0)));
  EXPECT_FALSE(s.on_ack(ack_of(176, 0), 0.1));
  EXPECT_TRUE(s.active());
}

TEST(CommandSender, StartReplacesAndCancelForgets) {
  CommandSender s({1.0, 3});
  Wire w;
  s.start(arm_command());
  (void)s.poll(0, {1, 1}, w.out());
  (void)s.poll(1, {1, 1}, w.out());
  ml::CommandLong mode;
  mode.command = 176;
  s.start(mode);
  EXPECT_EQ(s.attempts(), 0);
  (void)s.poll(1.1, {1, 1}, w.out());
  ASSERT_EQ(w.sent.size(), 3U);
  EXPECT_EQ(w.sent[2].command, 176);
  EXPECT_EQ(w.sent[2].confirmation, 0);
  s.cancel();
  EXPECT_FALSE(s.active());
  EXPECT_FALSE(s.poll(10, {1, 1}, w.out()));
  EXPECT_EQ(w.sent.size(), 3U);
}

}  // namespace
}  // namespace agv
