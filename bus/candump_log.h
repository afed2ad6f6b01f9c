// The candump log format, as `candump -l` writes it and `canplayer` and
// python-can's can.LogReader read it. One frame per line:
//
//   (SSSSSSSSSS.UUUUUU) IFACE FRAME
//
// seconds zero-padded to 10 digits, microseconds to 6 (the reader accepts
// 1..9 fraction digits), a single space between fields. FRAME is:
//
//   123#DEADBEEF              classic, 11-bit ID: 3 hex digits, 0..8 data bytes
//   12345678#11223344         classic, 29-bit ID: always 8 hex digits
//   123#                      classic, no data
//   123#R                     remote request, DLC 0
//   123#R3                    remote request, DLC 3 (one digit 0..8)
//   123#R8_E                  remote request, DLC 8 sent as raw DLC 14
//   123#0102030405060708_F    8 data bytes sent with raw DLC 15 (len8_dlc)
//   123##1AABB                FD: '##', a flags nibble (1 = BRS, 2 = ESI), then
//                             data; the length must be an FD length (0..8, 12,
//                             16, 20, 24, 32, 48, 64)
//   20000080#0000000000000000 error frame: CAN_ERR_FLAG in the 8-digit ID,
//                             error class in the low bits, 8 data bytes
//
// Hex digits are written upper-case and read in either case; '.' between
// data bytes is accepted when reading (candump -a style separators).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "bus/frame.h"

namespace vcanoid::bus {

struct CandumpEntry {
  int64_t timestamp_ns = 0;  // written with microsecond resolution
  std::string iface;
  Frame frame;
};

// Where and why a line did not parse. column is 1-based; 0 when ok.
struct CandumpError {
  size_t column = 0;
  std::string message;
  bool ok() const { return column == 0; }
};

// "(0000000001.234567) can0 123#DEADBEEF" (no newline). Negative timestamps
// are written as 0.
std::string format_candump_line(const CandumpEntry& entry);
// Parses one line (a trailing "\n" or "\r\n" is allowed). On error `out` is
// unspecified and the result names the column.
CandumpError parse_candump_line(std::string_view line, CandumpEntry& out);
// Parses just the FRAME field; column counts from 1 at its first character.
CandumpError parse_candump_frame(std::string_view text, Frame& out);

// Appends frames to a candump log file through a bounded buffer. It writes
// the buffer out every `flush_every_frames` frames, when the buffer would
// exceed `buffer_bytes`, on flush() and on close/destruction, so a process
// that is killed leaves a file that is complete up to its last flush.
class CandumpWriter {
 public:
  // Creates/truncates `path`. Throws std::runtime_error naming the path.
  explicit CandumpWriter(const std::string& path, size_t flush_every_frames = 64,
                         size_t buffer_bytes = 64 * 1024);
  ~CandumpWriter();  // flushes; errors are reported on stderr
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  void write(const CandumpEntry& entry);
  void write(int64_t timestamp_ns, const std::string& iface, const Frame& frame);
  // Throws std::runtime_error with the path and errno text when write(2) fails.
  void flush();
  void close();

  const std::string& path() const { return path_; }
  uint64_t frames_written() const { return frames_; }

 private:
  std::string path_;
  int fd_ = -1;
  size_t flush_every_frames_;
  size_t buffer_bytes_;
  size_t pending_frames_ = 0;
  uint64_t frames_ = 0;
  std::string buffer_;
};

}  // namespace vcanoid::bus
