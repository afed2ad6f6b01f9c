// Every (state, command) pair of the CiA 402 drive state machine: the legal
// ones go where CiA 402 says, every other one is refused.
#include "firmware/core/drive_state.h"

#include <gtest/gtest.h>

#include <map>
#include <utility>

namespace vcanoid::firmware {
namespace {

using S = DriveState;
using C = DriveCommand;

TEST(DriveControlword, DecodesTheCia402Patterns) {
  EXPECT_EQ(decode_controlword(kCwShutdown, 0), C::kShutdown);
  EXPECT_EQ(decode_controlword(0x000E, 0), C::kShutdown);
  EXPECT_EQ(decode_controlword(kCwSwitchOn, 0), C::kSwitchOn);
  EXPECT_EQ(decode_controlword(kCwEnableOperation, 0), C::kEnableOperation);
  EXPECT_EQ(decode_controlword(kCwDisableVoltage, 0), C::kDisableVoltage);
  EXPECT_EQ(decode_controlword(0x0004, 0), C::kDisableVoltage);
  EXPECT_EQ(decode_controlword(kCwQuickStop, 0), C::kQuickStop);
  EXPECT_EQ(decode_controlword(0x000B, 0), C::kQuickStop);
  EXPECT_EQ(decode_controlword(kCwFaultReset, 0), C::kFaultReset);
  EXPECT_EQ(decode_controlword(kCwFaultReset, kCwFaultReset), C::kNone);  // edge, not level
  EXPECT_EQ(decode_controlword(0x0086, 0x0006), C::kFaultReset);
  EXPECT_EQ(decode_controlword(0x0003, 0), C::kQuickStop);
  EXPECT_EQ(decode_controlword(0x0007, 0), C::kSwitchOn);
}

TEST(DriveStateMachine, EveryTransitionLegalAndIllegal) {
  // The legal table (state, command) -> next; everything else is refused.
  const std::map<std::pair<S, C>, S> legal = {
      {{S::kSwitchOnDisabled, C::kShutdown}, S::kReadyToSwitchOn},          // T2
      {{S::kSwitchOnDisabled, C::kDisableVoltage}, S::kSwitchOnDisabled},
      {{S::kSwitchOnDisabled, C::kQuickStop}, S::kSwitchOnDisabled},
      {{S::kReadyToSwitchOn, C::kSwitchOn}, S::kSwitchedOn},                // T3
      {{S::kReadyToSwitchOn, C::kShutdown}, S::kReadyToSwitchOn},
      {{S::kReadyToSwitchOn, C::kDisableVoltage}, S::kSwitchOnDisabled},    // T7
      {{S::kReadyToSwitchOn, C::kQuickStop}, S::kSwitchOnDisabled},         // T7
      {{S::kSwitchedOn, C::kEnableOperation}, S::kOperationEnabled},        // T4
      {{S::kSwitchedOn, C::kShutdown}, S::kReadyToSwitchOn},                // T6
      {{S::kSwitchedOn, C::kSwitchOn}, S::kSwitchedOn},
      {{S::kSwitchedOn, C::kDisableVoltage}, S::kSwitchOnDisabled},         // T10
      {{S::kSwitchedOn, C::kQuickStop}, S::kSwitchOnDisabled},              // T10
      {{S::kOperationEnabled, C::kSwitchOn}, S::kSwitchedOn},               // T5
      {{S::kOperationEnabled, C::kShutdown}, S::kReadyToSwitchOn},          // T8
      {{S::kOperationEnabled, C::kDisableVoltage}, S::kSwitchOnDisabled},   // T9
      {{S::kOperationEnabled, C::kQuickStop}, S::kQuickStopActive},         // T11
      {{S::kOperationEnabled, C::kEnableOperation}, S::kOperationEnabled},
      {{S::kQuickStopActive, C::kDisableVoltage}, S::kSwitchOnDisabled},    // T12
      {{S::kQuickStopActive, C::kEnableOperation}, S::kOperationEnabled},   // T16
      {{S::kQuickStopActive, C::kQuickStop}, S::kQuickStopActive},
      {{S::kFault, C::kFaultReset}, S::kSwitchOnDisabled},                  // T15
  };
  int legal_seen = 0, refused_seen = 0;
  for (int si = 0; si <= 7; ++si) {
    for (int ci = 1; ci <= 6; ++ci) {  // kNone is "no change" everywhere
      const auto s = static_cast<S>(si);
      const auto c = static_cast<C>(ci);
      const DriveTransition t = drive_transition(s, c);
      auto it = legal.find({s, c});
      if (it == legal.end()) {
        EXPECT_FALSE(t.accepted) << "state " << si << " command " << ci;
        ++refused_seen;
      } else {
        EXPECT_TRUE(t.accepted) << "state " << si << " command " << ci;
        EXPECT_EQ(t.next, it->second) << "state " << si << " command " << ci;
        ++legal_seen;
      }
    }
    EXPECT_TRUE(drive_transition(static_cast<S>(si), C::kNone).accepted);
  }
  EXPECT_EQ(legal_seen, static_cast<int>(legal.size()));
  EXPECT_EQ(refused_seen, 8 * 6 - static_cast<int>(legal.size()));
}

TEST(DriveStateMachine, TorqueFlowsOnlyInPoweredStates) {
  EXPECT_FALSE(drive_powered(S::kNotReady));
  EXPECT_FALSE(drive_powered(S::kSwitchOnDisabled));
  EXPECT_FALSE(drive_powered(S::kReadyToSwitchOn));
  EXPECT_FALSE(drive_powered(S::kSwitchedOn));
  EXPECT_TRUE(drive_powered(S::kOperationEnabled));
  EXPECT_TRUE(drive_powered(S::kQuickStopActive));
  EXPECT_TRUE(drive_powered(S::kFaultReactionActive));
  EXPECT_TRUE(drive_powered(S::kFault));
}

}  // namespace
}  // namespace vcanoid::firmware
