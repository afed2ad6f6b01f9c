// The host console's command language, parsed without side effects.
//
//   status                       every joint's state, position, target, torque;
//                                stops, held limbs, foreign frames, the body
//   joint NAME pos RAD           move one joint (checked by the safety supervisor)
//   pose NAME                    move every joint to a named pose (stand, zero, ...)
//   estop                        emergency stop on every bus (latched; ESTOP
//                                category 1: the joints' damping reaction)
//   stop 0|1|2                   an IEC 60204-1 stop of the whole body (latched;
//                                docs/safety.md): 0 torque off at once, 1 hold
//                                then torque off at standstill, 2 hold, drives on
//   reset                        release the e-stop, the body stop and held
//                                limbs, and reset every node
//   record start FILE            record every bus to FILE (candump log, virtual time)
//   record stop
//   wait SECONDS                 scripts: let virtual time pass
//   wait operational [SECONDS]   scripts: wait until every joint is operational
//                                (default timeout 5 s; failing it fails the script)
//   push BODY FX FY FZ SECONDS   push a body of the sim (N, ground frame) for a while
//   reach [to] X Y Z [left|right]  move a hand to a point (m, base frame: the root
//                                link's, x forward, z up) by the arm IK; the
//                                arm nearer the point unless one is named.
//                                "reach the red cup" (no numbers) is for the
//                                language pipeline
//   listen FILE.wav              speech from a WAV file, through the language pipeline
//   confirm always|significant|never   when plans ask before they run
//   login NAME [file PATH]       authenticate an enrolled operator (docs/safety.md):
//                                a terminal asks without echo; from a script or a
//                                socket the next line is the passphrase, or PATH's first line
//   logout
//   speed PERCENT                scale every motion (speed 25%); raising it is privileged
//   limits VEL ACC JERK          the supervisor's caps (rad/s, rad/s^2, rad/s^3; privileged)
//   check on|off NAME            switch a supervisor check (off is privileged)
//   help, quit
//
// Blank lines and lines starting with '#' are ignored. A line whose first
// word is no command ("stand up and wave", "yes") is for the language
// pipeline: the result says so with `natural_language`.
#pragma once

#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace vcanoid::host {

struct CmdNone {};
struct CmdStatus {};
struct CmdJoint { std::string joint; double position_rad = 0; };
struct CmdPose { std::string pose; };
struct CmdEstop {};
struct CmdStop { int category = 2; };  // IEC 60204-1 category 0, 1 or 2
struct CmdReset {};
struct CmdRecordStart { std::string path; };
struct CmdRecordStop {};
struct CmdWait { double seconds = 0; };
struct CmdWaitOperational { double timeout_s = 5.0; };
struct CmdPush { std::string body; double fx_N = 0, fy_N = 0, fz_N = 0, duration_s = 0; };
struct CmdListen { std::string wav_path; };
struct CmdReach { double x_m = 0, y_m = 0, z_m = 0; std::string hand; };  // hand "" = the nearer arm
struct CmdConfirm { std::string policy; };  // always | significant | never
struct CmdLogin { std::string name, passphrase_file; };  // passphrase_file "" = ask / next line
struct CmdLogout {};
struct CmdSpeed { double scale = 1.0; };                 // 0 < scale <= 1
struct CmdLimits { double velocity_rad_s = 0, accel_rad_s2 = 0, jerk_rad_s3 = 0; };
struct CmdCheck { std::string name; bool on = true; };
struct CmdHelp {};
struct CmdQuit {};

using ConsoleCommand = std::variant<CmdNone, CmdStatus, CmdJoint, CmdPose, CmdEstop, CmdReset, CmdRecordStart,
                                    CmdRecordStop, CmdWait, CmdWaitOperational, CmdPush, CmdListen, CmdConfirm,
                                    CmdLogin, CmdLogout, CmdSpeed, CmdLimits, CmdCheck, CmdHelp, CmdQuit, CmdReach,
                                    CmdStop>;

struct ParseResult {
  ConsoleCommand command;
  std::string error;  // empty on success; else says what was expected
  // The first word is no console command: the line is for the language
  // pipeline (error still says "unknown command", for when it is not
  // understood there either).
  bool natural_language = false;
  bool ok() const { return error.empty(); }
};

// Parses one console line. Names are not checked here (the host does that
// against the robot), only the shape of the line and the numbers.
ParseResult parse_console_line(std::string_view line);

// The command words, for completion and help.
const std::vector<std::string>& console_words();
const char* console_help();

// Tab completion that knows the line's grammar: the candidates for the word
// being typed (`word`, a prefix) after the words before it on the line.
//   (first word)   command words          pose <Tab>     pose names
//   joint <Tab>    joint names            joint NAME <Tab>   its sub-commands (pos)
//   record <Tab>   start, stop            wait <Tab>     operational
//   confirm <Tab>  always, significant, never
// Anywhere else (a number, a file, plain English): no candidates.
std::vector<std::string> console_completions(std::string_view before, std::string_view word,
                                             const std::vector<std::string>& joints,
                                             const std::vector<std::string>& poses);

// "did you mean X?" helper: the candidate closest to `word` by edit
// distance, or "" when none is close.
std::string closest_match(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace vcanoid::host
