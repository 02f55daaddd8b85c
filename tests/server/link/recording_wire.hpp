#pragma once
// The wire of the socket-free protocol tests: a Send callback that records every message sent,
// in order. Test-only.
#include <vector>

namespace agv::test {

/// Records what a protocol state machine sends through the callback out() returns; `Send` is the
/// machine's callback type, taking a `const Message&`.
template <class Message, class Send>
struct RecordingWire {
  std::vector<Message> sent;
  Send out() {
    return [this](const Message& m) { sent.push_back(m); };
  }
};

}  // namespace agv::test
