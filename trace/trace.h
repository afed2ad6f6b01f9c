// CAN traces: one record type and a reader and a writer for each file format
// engineers already use. Every reader takes the whole file as bytes, never
// crashes on malformed input, and throws TraceError naming `file:line` (text
// formats) or `file: byte N` (binary formats). Binary readers stop cleanly at
// the last whole record of a truncated file and report the bytes they left.
//
// A Record is a frame seen on a named interface at a time, or a marker that
// says `dropped` frames were lost there (a recorder's bounded buffer
// overflowed). Formats and what they keep:
//
// candump (.log) -- bus/candump_log.h, as `candump -l` writes it:
//   (1700000000.000100) can0 123#DEADBEEF
//   (1700000000.000200) can0 321##1AABBCCDD T        " T" = transmitted (python-can)
//   DROPCOUNT: dropped 5 CAN frames on 'can0' socket (total drops 5)
//   Lines that do not start with '(' are skipped, as canplayer skips them;
//   DROPCOUNT lines become drop markers. Interface names may be padded
//   ("(1.000000)  can0  123#11"). Keeps everything except sub-microsecond time.
//
// Vector ASC (.asc), as log2asc and CANoe write it:
//   date Tue Nov 14 22:13:20 2023
//   base hex  timestamps absolute
//   no internal events logged
//   // vcanoid channel 2 = leg_l
//      0.000100 1  123             Rx   d 4 DE AD BE EF
//      0.000200 2  12345678x       Tx   d 2 11 22
//      0.000300 1  123             Rx   r 3
//      0.000400 CANFD   1 Rx        321                                   1 0 4  4 AA BB CC DD   130000  130     3000 0 0 0 0 0
//      0.000500 1  ErrorFrame
//   // vcanoid dropped 5 on channel 1
//   Times are seconds after the `date` (UTC, whole seconds); `timestamps
//   relative` means each after the previous line. `base dec` gives decimal IDs
//   and data. Channel N is interface "can<N-1>" unless a `// vcanoid channel`
//   comment names it. In CANFD lines: brs esi dlc(hex) length(dec) data, then
//   duration, bit count and flags (hex: 0x1000 EDL, 0x2000 BRS, 0x4000 ESI,
//   0x10 remote); a CANFD line with EDL clear is a classic frame (`log2asc -f`).
//   ErrorFrame reads as 20000080#0000000000000000 (as asc2log does); other
//   error classes and data, and classic raw DLCs 9..15, are lost.
//
// Vector BLF (.blf): a 144-byte "LOGG" file header, then LOG_CONTAINER (10)
//   objects holding zlib-deflated (method 2) or stored (0) object streams:
//   CAN_MESSAGE (1) / CAN_MESSAGE2 (86): channel u16, flags u8 (0x80 remote,
//     0x01 Tx), dlc u8, id u32 (bit 31 = 29-bit), data[8]
//   CAN_FD_MESSAGE (100): channel, flags, dlc, id, frame length u32, bit
//     count u8, fd flags u8 (1 EDL, 2 BRS, 4 ESI), valid bytes u8, 5 pad, data[64]
//   CAN_FD_MESSAGE_64 (101): channel u8, dlc, valid bytes, tx count, id,
//     frame length, flags u32 (0x1000 EDL, 0x2000 BRS, 0x4000 ESI, 0x10
//     remote), 6 more u32/u16/u8 fields, direction u8, ext offset, crc, data
//   CAN_ERROR_EXT (73): channel, length, flags, ecc, position, dlc, frame
//     length, id, ext flags, data[8]
//   Every object starts "LOBJ", header size u16, header version u16 (1 or 2),
//   object size u32, type u32, then flags u32 (1 = 10 us, 2 = 1 ns units) and
//   a u64 time after the header's start time. Channel N is "can<N-1>"; other
//   interface names and drop markers are lost.
//
// pcap (.pcap) and pcapng (.pcapng), LINKTYPE_CAN_SOCKETCAN (227): each
//   packet is the SocketCAN frame with its ID and flags big-endian:
//     u32 can_id (BE, EFF/RTR/ERR flags) | u8 len | u8 fd flags (0x04 FDF,
//     0x01 BRS, 0x02 ESI) | u8 reserved | u8 len8_dlc | data[len]
//   Classic frames are written as 16 bytes, FD frames as 72. pcap writes
//   nanosecond time (magic a1b23c4d) and reads micro too, either byte order;
//   it keeps no interface names or drops. pcapng keeps each interface's name
//   (IDB if_name) and writes drops as the interface statistics block's
//   isb_ifdrop counter.
//
// CSV (.csv), python-can 4.1's CSVWriter/CSVReader format: one header line,
// then one row per frame; dlc is the byte count, data is base64:
//   timestamp,arbitration_id,extended,remote,error,dlc,data
//   1767225600.000100,0x123,0,0,0,4,3q2+7w==
//   1767225600.000200,0x12345678,1,0,0,2,ESI=
//   1767225600.000300,0x7ff,0,1,0,3,
//   1767225600.000400,0x321,0,0,0,12,qrvM3QECAwQFBgcI        (more than 8 bytes: read as FD)
//   1767225600.000500,0x80,0,0,1,8,AAAAAAAAAAA=
//   Written with microseconds; read with python's repr(float) too ("1.5e-05").
//   No channel (reads as can0), no Tx flag, no drop markers, no FD flags
//   (BRS/ESI, FD frames of up to 8 bytes), no classic raw DLCs 9..15.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "bus/frame.h"

namespace vcanoid::trace {

// The trace layer sits on the bus layer: its frame model and candump codec
// are this namespace's vocabulary.
using namespace vcanoid::bus;

struct Record {
  int64_t timestamp_ns = 0;
  std::string iface;
  Frame frame;          // unused in a drop marker
  bool tx = false;      // transmitted by the recording node (ASC/BLF Tx, candump " T")
  uint64_t dropped = 0; // > 0: a marker that this many frames were lost on iface
  bool is_drop() const { return dropped > 0; }
};

enum class Format : uint8_t { kCandump = 0, kAsc = 1, kBlf = 2, kPcap = 3, kPcapng = 4, kCsv = 5 };

const char* to_string(Format f);
// "candump"/"log", "asc", "blf", "pcap", "pcapng", "csv".
std::optional<Format> format_from_name(std::string_view name);
// By extension: .log .asc .blf .pcap .pcapng .csv.
std::optional<Format> format_from_path(std::string_view path);
// Like format_from_path, but throws std::runtime_error naming the path.
Format require_format(const std::string& path);

// Time bases. A lockstep run's virtual time starts at 0; its recordings carry
// epoch time, as real candump logs do, so that can-utils (log2asc writes a
// `date` header whenever the seconds are 0) and python-can see ordinary
// timestamps: recorded = virtual + base. The base is `--epoch SECONDS` on
// `vcanoid up` and `vcanoid trace record`, by default the fixed
// kDefaultEpochBase_s, so that two lockstep runs stay byte-identical. No line
// in the file says the base (python-can's candump reader takes every
// non-empty line for a frame): commands that show virtual time take the same
// `--epoch`. A timestamp before the base is taken as virtual time already (a
// recording from before recordings carried epoch time). trace/bus_recording.h
// writes every recording of a robot on this base.
constexpr int64_t kDefaultEpochBase_s = 1'767'225'600;  // 2026-01-01T00:00:00Z
// Largest --epoch accepted: 2100-01-01T00:00:00Z, far inside int64 nanoseconds.
constexpr int64_t kMaxEpochBase_s = 4'102'444'800;
// The virtual time of a recorded timestamp, and its epoch time. A base
// outside 0..int64 nanoseconds changes nothing.
int64_t to_virtual_ns(int64_t timestamp_ns, int64_t epoch_base_s);
int64_t to_epoch_ns(int64_t timestamp_ns, int64_t epoch_base_s);
// What trace commands show: the file's own timestamps, or either base.
enum class TimeView : uint8_t { kAsRecorded = 0, kEpoch = 1, kVirtual = 2 };
// "epoch", "virtual"; nullopt for anything else.
std::optional<TimeView> time_view_from_name(std::string_view name);
struct TimeOptions {
  TimeView view = TimeView::kAsRecorded;
  int64_t epoch_base_s = kDefaultEpochBase_s;
};
// Rewrites r's timestamps (the record's and its frame's) for `o.view`.
void apply_time_view(const TimeOptions& o, Record& r);

class TraceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Reader {
 public:
  virtual ~Reader() = default;
  // Next record; false at the end. Throws TraceError naming the location.
  virtual bool next(Record& out) = 0;
  // Bytes after the last whole record of a truncated binary file.
  size_t truncated_bytes() const { return truncated_bytes_; }

 protected:
  size_t truncated_bytes_ = 0;
};

// `name` is used in error messages (the path).
std::unique_ptr<Reader> make_reader(Format format, std::string bytes, std::string name);
// Reads the whole file; throws std::runtime_error naming the path.
std::unique_ptr<Reader> open_reader(const std::string& path, std::optional<Format> format = {});
struct ReadResult {
  std::vector<Record> records;
  size_t truncated_bytes = 0;
};
ReadResult read_all(const std::string& path, std::optional<Format> format = {});

struct WriterOptions {
  size_t flush_every_records = 64;  // write out after this many records
  size_t buffer_bytes = 64 * 1024;  // or when the buffer would grow past this
};

// Writes one file through a bounded buffer; what is flushed is readable even
// if the process is killed later. Throws std::runtime_error naming the path.
class Writer {
 public:
  virtual ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  void write(const Record& r);
  void flush();
  void close();  // flushes and finalises headers; also done by the destructor

  // What this format could not keep of the records written so far, one
  // phrase each (for example "interface names").
  const std::set<std::string>& losses() const { return losses_; }
  uint64_t records_written() const { return records_; }
  const std::string& path() const { return path_; }

 protected:
  Writer(std::string path, WriterOptions options);
  virtual void encode(const Record& r) = 0;     // appends to buffer_
  virtual void seal() {}                         // moves pending data into buffer_ before a flush
  virtual void finish() {}                       // after the last flush, before close
  void pwrite_at(uint64_t offset, const void* data, size_t n);
  uint64_t file_offset() const { return written_; }
  void lose(const std::string& what) { losses_.insert(what); }
  // For derived destructors, which must close while their finish() still
  // exists: closes and reports an error on stderr instead of throwing.
  void close_quietly() noexcept;
  void write_buffer();

  std::string buffer_;
  WriterOptions options_;

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t written_ = 0;
  uint64_t records_ = 0;
  size_t pending_ = 0;
  std::set<std::string> losses_;
};

std::unique_ptr<Writer> open_writer(const std::string& path, std::optional<Format> format = {},
                                    WriterOptions options = {});

// Copies every record of `in` into `out`; the result names what `out` could
// not keep. Throws TraceError/std::runtime_error naming the file.
struct ConvertResult {
  uint64_t records = 0;
  size_t truncated_bytes = 0;
  std::set<std::string> losses;
};
ConvertResult convert(const std::string& in, const std::string& out, std::optional<Format> in_format = {},
                      std::optional<Format> out_format = {}, const TimeOptions& time = {});

// Shared by the formats: interface <-> 1-based channel number ("can3" <-> 4).
std::optional<uint16_t> channel_of_canonical_name(std::string_view iface);
std::string canonical_name_of_channel(unsigned channel);

}  // namespace vcanoid::trace
