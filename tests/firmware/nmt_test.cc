// Every (state, NMT command) pair of the network state machine
// (firmware/core/nmt.h): the legal ones go where nmt.h lists, START where it
// cannot apply is refused, and everything else changes nothing.
#include "firmware/core/nmt.h"

#include <gtest/gtest.h>

#include <map>
#include <utility>

namespace vcanoid::firmware {
namespace {

using S = NodeState;
using C = protocol::NmtCommand;
using A = NmtTransition::Action;

constexpr S kStates[] = {S::kBoot, S::kPreOperational, S::kOperational, S::kSafe, S::kFault, S::kStopped};
constexpr C kCommands[] = {C::kStart, C::kStop, C::kEnterPreOperational, C::kResetNode, C::kResetCommunication};

TEST(NmtStateMachine, EveryStateAndCommand) {
  const std::map<std::pair<S, C>, S> enter = {
      {{S::kPreOperational, C::kStart}, S::kOperational},
      {{S::kStopped, C::kStart}, S::kOperational},
      {{S::kPreOperational, C::kStop}, S::kStopped},
      {{S::kOperational, C::kStop}, S::kStopped},
      {{S::kOperational, C::kEnterPreOperational}, S::kPreOperational},
      {{S::kStopped, C::kEnterPreOperational}, S::kPreOperational},
  };
  for (S s : kStates) {
    for (C c : kCommands) {
      const NmtTransition t = nmt_transition(s, static_cast<uint8_t>(c));
      const auto where = "state " + std::to_string(static_cast<int>(s)) + ", command " +
                         std::to_string(static_cast<int>(c));
      if (c == C::kResetNode || c == C::kResetCommunication) {
        EXPECT_EQ(t.action, A::kReset) << where;
        EXPECT_EQ(t.next, S::kBoot) << where;
      } else if (auto it = enter.find({s, c}); it != enter.end()) {
        EXPECT_EQ(t.action, A::kEnter) << where;
        EXPECT_EQ(t.next, it->second) << where;
      } else if (c == C::kStart && s != S::kOperational) {
        EXPECT_EQ(t.action, A::kRefuse) << where;  // Boot, Safe, Fault: a latched state needs a fault reset
        EXPECT_EQ(t.next, s) << where;
      } else {
        EXPECT_EQ(t.action, A::kNone) << where;
        EXPECT_EQ(t.next, s) << where;
      }
    }
  }
}

TEST(NmtStateMachine, AnUnknownCommandChangesNothing) {
  for (S s : kStates) {
    for (uint8_t raw : {0, 3, 127, 131, 255}) {
      const NmtTransition t = nmt_transition(s, raw);
      EXPECT_EQ(t.action, A::kNone) << static_cast<int>(raw);
      EXPECT_EQ(t.next, s);
    }
  }
}

TEST(NmtLatch, TheFirstFaultWinsAndASecondSafeChangesNothing) {
  EXPECT_FALSE(latch_replaces(S::kFault, S::kFault));
  EXPECT_FALSE(latch_replaces(S::kFault, S::kSafe));
  EXPECT_FALSE(latch_replaces(S::kSafe, S::kSafe));
  EXPECT_TRUE(latch_replaces(S::kSafe, S::kFault));  // a fault overrides a safe stop
  EXPECT_TRUE(latch_replaces(S::kOperational, S::kSafe));
  EXPECT_TRUE(latch_replaces(S::kPreOperational, S::kFault));
}

TEST(NmtLatch, FaultResetReturnsToTheStateBeforeTheLatchButNeverToBoot) {
  EXPECT_EQ(state_after_fault_reset(S::kOperational), S::kOperational);
  EXPECT_EQ(state_after_fault_reset(S::kStopped), S::kStopped);
  EXPECT_EQ(state_after_fault_reset(S::kBoot), S::kPreOperational);
}

}  // namespace
}  // namespace vcanoid::firmware
