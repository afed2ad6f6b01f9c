// ISO 15765-2 (ISO-TP) transport on classic 8-byte CAN frames, normal
// addressing: single (SF), first (FF), consecutive (CF) and flow-control
// (FC) frames, block size, STmin, sequence numbers and the N_Bs / N_Cr
// timeouts. The firmware receives firmware images with Receiver; the host's
// flasher (host/firmware_update.cc) sends them with Sender. Both are fixed
// size: no heap, no exceptions, no OS headers.
//
// PCI (byte 0, high nibble):
//   SF  0x0L             L = payload length 1..7, payload in bytes 1..L
//   FF  0x1H LL          12-bit message length 8..4095, first 6 payload bytes
//   CF  0x2N             sequence number N = 1, 2, .. 15, 0, 1, .. ; 7 bytes
//   FC  0x3S BS ST       S: 0 continue, 1 wait, 2 overflow; BS block size
//                        (0 = no further FC); ST STmin (0..127 ms,
//                        0xF1..0xF9 = 100..900 us)
// Frames are always sent 8 bytes long, padded with kPadding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace vcanoid::firmware::isotp {

inline constexpr uint8_t kFrameLen = 8;
inline constexpr uint8_t kPadding = 0xCC;
inline constexpr size_t kMaxMessage = 4095;  // the 12-bit FF_DL
inline constexpr int64_t kDefaultTimeoutNs = 1'000'000'000;  // N_Bs and N_Cr: 1000 ms

enum class FlowStatus : uint8_t { kContinue = 0, kWait = 1, kOverflow = 2 };

// Stable numbers: they end up in the transfer's error report.
enum class Error : uint8_t {
  kNone = 0,
  kWrongSequence = 1,  // a CF with an unexpected sequence number
  kTimeout = 2,        // N_Cr (receiver) or N_Bs (sender) expired
  kOverflow = 3,       // the message does not fit (receiver), or FC overflow (sender)
  kBadFrame = 4,       // malformed PCI or length
  kInterrupted = 5,    // a new SF/FF arrived during a reception
  kBusy = 6,           // sender: start() while a transfer runs
};

// STmin byte -> nanoseconds (ISO 15765-2; reserved values mean 127 ms).
constexpr int64_t st_min_ns(uint8_t st) {
  if (st <= 0x7F) return static_cast<int64_t>(st) * 1'000'000;
  if (st >= 0xF1 && st <= 0xF9) return static_cast<int64_t>(st - 0xF0) * 100'000;
  return 127'000'000;
}

inline void make_flow_control(FlowStatus fs, uint8_t block_size, uint8_t st_min, uint8_t (&out)[kFrameLen]) {
  std::memset(out, kPadding, kFrameLen);
  out[0] = static_cast<uint8_t>(0x30 | static_cast<uint8_t>(fs));
  out[1] = block_size;
  out[2] = st_min;
}

// A single frame carrying `len` (1..7) bytes.
inline bool make_single(const uint8_t* data, size_t len, uint8_t (&out)[kFrameLen]) {
  if (len < 1 || len > 7) return false;
  std::memset(out, kPadding, kFrameLen);
  out[0] = static_cast<uint8_t>(len);
  std::memcpy(out + 1, data, len);
  return true;
}

// Receives one message at a time into a buffer of Capacity bytes.
template <size_t Capacity = kMaxMessage>
class Receiver {
 public:
  enum class Result : uint8_t {
    kIgnored = 0,     // nothing for us (an FC, a stray CF, padding only)
    kInProgress = 1,  // a multi-frame message is being received
    kComplete = 2,    // message() holds a whole message
    kError = 3,       // the reception was aborted: error()
  };

  Receiver(uint8_t block_size = 8, uint8_t st_min = 0, int64_t timeout_ns = kDefaultTimeoutNs)
      : block_size_(block_size), st_min_(st_min), timeout_ns_(timeout_ns) {}

  // One received frame. When `reply_out` is set, the caller must send `reply`
  // (a flow-control frame) to the peer.
  Result on_frame(const uint8_t* d, size_t len, int64_t now_ns, uint8_t (&reply)[kFrameLen], bool& reply_out) {
    reply_out = false;
    if (len < 1) return Result::kIgnored;
    const uint8_t type = d[0] >> 4;
    switch (type) {
      case 0: {  // SF
        const size_t n = d[0] & 0x0F;
        const bool was_busy = active_;
        active_ = false;
        if (n < 1 || n > 7 || len < 1 + n) return fail(Error::kBadFrame);
        std::memcpy(buf_, d + 1, n);
        size_ = n;
        if (was_busy) ++interrupted_;
        return Result::kComplete;
      }
      case 1: {  // FF
        if (len < kFrameLen) return fail(Error::kBadFrame);
        if (active_) ++interrupted_;
        active_ = false;
        const size_t total = static_cast<size_t>(d[0] & 0x0F) << 8 | d[1];
        if (total < 8) return fail(Error::kBadFrame);  // fits a SF: malformed (and 0 = 32-bit escape, unsupported)
        if (total > Capacity) {
          make_flow_control(FlowStatus::kOverflow, 0, 0, reply);
          reply_out = true;
          return fail(Error::kOverflow);
        }
        std::memcpy(buf_, d + 2, 6);
        expected_ = total;
        size_ = 6;
        next_sn_ = 1;
        active_ = true;
        last_ns_ = now_ns;
        send_cts(reply, reply_out);
        return Result::kInProgress;
      }
      case 2: {  // CF
        if (!active_) return Result::kIgnored;
        if ((d[0] & 0x0F) != next_sn_) {
          active_ = false;
          return fail(Error::kWrongSequence);
        }
        const size_t want = expected_ - size_ < 7 ? expected_ - size_ : 7;
        if (len < 1 + want) {
          active_ = false;
          return fail(Error::kBadFrame);
        }
        std::memcpy(buf_ + size_, d + 1, want);
        size_ += want;
        next_sn_ = (next_sn_ + 1) & 0x0F;
        last_ns_ = now_ns;
        if (size_ == expected_) {
          active_ = false;
          return Result::kComplete;
        }
        if (block_size_ != 0 && --block_left_ == 0) send_cts(reply, reply_out);
        return Result::kInProgress;
      }
      default: return Result::kIgnored;  // FC frames are for senders; 4..15 reserved
    }
  }

  // Call every tick: aborts a reception whose next CF is overdue (N_Cr).
  Result poll(int64_t now_ns) {
    if (active_ && now_ns - last_ns_ > timeout_ns_) {
      active_ = false;
      return fail(Error::kTimeout);
    }
    return active_ ? Result::kInProgress : Result::kIgnored;
  }

  void abort() { active_ = false; }
  bool active() const { return active_; }
  const uint8_t* message() const { return buf_; }
  size_t size() const { return size_; }
  size_t expected() const { return active_ ? expected_ : size_; }
  Error error() const { return error_; }
  uint32_t interrupted() const { return interrupted_; }

 private:
  Result fail(Error e) {
    error_ = e;
    size_ = 0;
    return Result::kError;
  }
  void send_cts(uint8_t (&reply)[kFrameLen], bool& reply_out) {
    make_flow_control(FlowStatus::kContinue, block_size_, st_min_, reply);
    reply_out = true;
    block_left_ = block_size_;
  }

  uint8_t buf_[Capacity] = {};
  size_t size_ = 0;
  size_t expected_ = 0;
  uint8_t next_sn_ = 1;
  uint8_t block_left_ = 0;
  bool active_ = false;
  int64_t last_ns_ = 0;
  Error error_ = Error::kNone;
  uint32_t interrupted_ = 0;
  uint8_t block_size_;
  uint8_t st_min_;
  int64_t timeout_ns_;
};

// Sends one message at a time; it does not copy it, so the caller keeps the
// bytes alive until done() or failed().
class Sender {
 public:
  enum class Result : uint8_t {
    kIdle = 0,     // nothing to send (no transfer, or waiting for FC / STmin)
    kFrame = 1,    // send `out` now
    kDone = 2,     // the last frame went out
    kError = 3,    // aborted: error()
  };

  explicit Sender(int64_t timeout_ns = kDefaultTimeoutNs) : timeout_ns_(timeout_ns) {}

  Error start(const uint8_t* data, size_t len, int64_t now_ns) {
    if (state_ == State::kWaitFc || state_ == State::kSending || state_ == State::kFirst) return Error::kBusy;
    if (len < 1 || len > kMaxMessage) return Error::kOverflow;
    data_ = data;
    len_ = len;
    sent_ = 0;
    next_sn_ = 1;
    error_ = Error::kNone;
    state_ = State::kFirst;
    wait_start_ns_ = now_ns;
    return Error::kNone;
  }

  // A frame from the peer (flow control).
  void on_frame(const uint8_t* d, size_t len, int64_t now_ns) {
    if (len < 3 || (d[0] >> 4) != 3 || state_ != State::kWaitFc) return;
    switch (static_cast<FlowStatus>(d[0] & 0x0F)) {
      case FlowStatus::kContinue:
        block_size_ = d[1];
        block_left_ = d[1];
        st_min_ns_ = st_min_ns(d[2]);
        next_frame_ns_ = now_ns;
        state_ = State::kSending;
        break;
      case FlowStatus::kWait: wait_start_ns_ = now_ns; break;  // N_Bs restarts
      case FlowStatus::kOverflow:
        error_ = Error::kOverflow;
        state_ = State::kFailed;
        break;
      default:
        error_ = Error::kBadFrame;
        state_ = State::kFailed;
        break;
    }
  }

  // The next frame to send at `now_ns`, if any. Call until it returns kIdle.
  Result poll(int64_t now_ns, uint8_t (&out)[kFrameLen]) {
    switch (state_) {
      case State::kFirst:
        if (len_ <= 7) {
          make_single(data_, len_, out);
          sent_ = len_;
          state_ = State::kDone;
          return Result::kFrame;
        }
        std::memset(out, kPadding, kFrameLen);
        out[0] = static_cast<uint8_t>(0x10 | (len_ >> 8));
        out[1] = static_cast<uint8_t>(len_ & 0xFF);
        std::memcpy(out + 2, data_, 6);
        sent_ = 6;
        state_ = State::kWaitFc;
        wait_start_ns_ = now_ns;
        return Result::kFrame;
      case State::kWaitFc:
        if (now_ns - wait_start_ns_ > timeout_ns_) {
          error_ = Error::kTimeout;
          state_ = State::kFailed;
          return Result::kError;
        }
        return Result::kIdle;
      case State::kSending: {
        if (now_ns < next_frame_ns_) return Result::kIdle;
        std::memset(out, kPadding, kFrameLen);
        out[0] = static_cast<uint8_t>(0x20 | next_sn_);
        const size_t n = len_ - sent_ < 7 ? len_ - sent_ : 7;
        std::memcpy(out + 1, data_ + sent_, n);
        sent_ += n;
        next_sn_ = (next_sn_ + 1) & 0x0F;
        next_frame_ns_ = now_ns + st_min_ns_;
        if (sent_ == len_) {
          state_ = State::kDone;
        } else if (block_size_ != 0 && --block_left_ == 0) {
          state_ = State::kWaitFc;
          wait_start_ns_ = now_ns;
        }
        return Result::kFrame;
      }
      case State::kDone: return Result::kDone;
      case State::kFailed: return Result::kError;
      case State::kIdle: return Result::kIdle;
    }
    return Result::kIdle;
  }

  bool busy() const { return state_ == State::kFirst || state_ == State::kWaitFc || state_ == State::kSending; }
  size_t sent() const { return sent_; }
  Error error() const { return error_; }

 private:
  enum class State : uint8_t { kIdle, kFirst, kWaitFc, kSending, kDone, kFailed };
  State state_ = State::kIdle;
  const uint8_t* data_ = nullptr;
  size_t len_ = 0;
  size_t sent_ = 0;
  uint8_t next_sn_ = 1;
  uint8_t block_size_ = 0;
  uint8_t block_left_ = 0;
  int64_t st_min_ns_ = 0;
  int64_t next_frame_ns_ = 0;
  int64_t wait_start_ns_ = 0;
  int64_t timeout_ns_;
  Error error_ = Error::kNone;
};

}  // namespace vcanoid::firmware::isotp
