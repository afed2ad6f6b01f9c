#include "host/language/grammar.h"

#include <algorithm>

// The table below leaves trailing fields at their defaults on purpose.
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

namespace vcanoid::language {
namespace {

std::vector<Synonym> directions4() {
  return {{"forward", "forward"},   {"forwards", "forward"}, {"ahead", "forward"},  {"straight", "forward"},
          {"backward", "backward"}, {"backwards", "backward"}, {"back", "backward"}, {"left", "left"},
          {"right", "right"}};
}
std::vector<Synonym> look_directions() {
  return {{"left", "left"}, {"right", "right"}, {"up", "up"},           {"down", "down"},
          {"ahead", "forward"}, {"forward", "forward"}, {"straight", "forward"}, {"behind", "behind"},
          {"around", "around"}};
}

ParamSpec object_param(bool required) {
  ParamSpec p{"object", ParamType::kObject};
  p.required = required;
  return p;
}
ParamSpec colour_param() { return {"colour", ParamType::kColour}; }
ParamSpec size_param() { return {"size", ParamType::kSize}; }
ParamSpec location_param(const char* name, bool required) {
  ParamSpec p{name, ParamType::kLocation};
  p.required = required;
  return p;
}

Grammar build() {
  Grammar g;
  auto& a = g.actions;
  const std::vector<Synonym> metres = {{"meters", "m"},      {"meter", "m"},   {"metres", "m"},   {"metre", "m"},
                                       {"m", "m"},           {"centimeters", "m", 0.01}, {"centimetres", "m", 0.01},
                                       {"cm", "m", 0.01},    {"feet", "m", 0.3048},      {"foot", "m", 0.3048},
                                       {"steps", "m", 0.5},  {"step", "m", 0.5}};
  const std::vector<Synonym> speed = {{"meters per second", "m/s"}, {"metres per second", "m/s"},
                                      {"meter per second", "m/s"},  {"metre per second", "m/s"},
                                      {"m/s", "m/s"},               {"m s", "m/s"}};
  const std::vector<Synonym> degrees = {{"degrees", "deg"}, {"degree", "deg"}, {"deg", "deg"}};
  const std::vector<Synonym> seconds = {{"seconds", "s"}, {"second", "s"}, {"secs", "s"}, {"sec", "s"},
                                        {"s", "s"},       {"minutes", "s", 60}, {"minute", "s", 60},
                                        {"min", "s", 60}};

  a.push_back({"stand", "stand up in the stand pose", {"stand up", "stand", "get up", "rise", "stand straight",
                                                       "straighten up", "stand tall", "get back up",
                                                       "get back on your feet", "get on your feet",
                                                       "back on your feet"},
               {}, {Precondition::kNotEstopped}, {"posture=standing"}, 2.0, true, false, "pose stand"});
  a.push_back({"sit", "sit down", {"sit down", "sit", "take a seat", "have a seat"}, {},
               {Precondition::kNotEstopped}, {"posture=sitting"}, 3.0, true, false, ""});
  a.push_back({"squat", "squat", {"squat down", "squat", "crouch down", "crouch", "duck", "kneel down", "kneel", "get down", "get low", "lower", "bend your knees", "bend down"}, {},
               {Precondition::kNotEstopped}, {"posture=squatting"}, 3.0, true, false, ""});
  {
    ParamSpec dist{"distance_m", ParamType::kNumber, 0.05, 10.0, std::nullopt, "1", metres};
    ParamSpec dir{"direction", ParamType::kEnum, 0, 0, std::nullopt, "forward", {}, directions4()};
    ParamSpec spd{"speed_m_s", ParamType::kNumber, 0.05, 2.0, 0.5, "0.3", speed};
    spd.values = {{"slowly", "0.15"}, {"slow", "0.15"}, {"carefully", "0.15"}, {"quickly", "0.5"},
                  {"fast", "0.5"},    {"briskly", "0.5"}};
    a.push_back({"walk", "walk a distance in a direction, or to a known location",
                 {"walk", "go", "move", "step", "head", "come", "take a step", "take steps", "back up|direction=backward", "step back|direction=backward", "go back|direction=backward", "move back|direction=backward", "walk back|direction=backward", "come back|direction=backward",
                  "drive", "travel", "proceed", "get to", "get over to", "make your way", "shuffle"},
                 {dist, dir, spd, location_param("destination", false)},
                 {Precondition::kNotEstopped, Precondition::kLocationKnown, Precondition::kNotRestricted},
                 {"position=moved"}, 1.0, true, false, ""});
  }
  {
    ParamSpec ang{"angle_deg", ParamType::kNumber, 1, 360, std::nullopt, "90", degrees};
    ParamSpec dir{"direction", ParamType::kEnum, 0, 0, std::nullopt, "left", {}, {{"left", "left"}, {"right", "right"},
                                                                                 {"clockwise", "right"},
                                                                                 {"counterclockwise", "left"},
                                                                                 {"counter clockwise", "left"},
                                                                                 {"anticlockwise", "left"},
                                                                                 {"anti clockwise", "left"}}};
    ang.values = {{"the other way", "180"}, {"the opposite way", "180"}, {"the opposite direction", "180"}};
    a.push_back({"turn", "turn on the spot", {"turn around|angle_deg=180", "turn", "rotate", "spin around|angle_deg=360", "spin", "about face|angle_deg=180",
                  "turn round|angle_deg=180", "face the other way|angle_deg=180",
                  "face the opposite way|angle_deg=180", "face the opposite direction|angle_deg=180",
                  "u turn|angle_deg=180"},
                 {ang, dir}, {Precondition::kNotEstopped}, {"heading=changed"}, 1.0, true, false, ""});
  }
  {
    ParamSpec dir{"direction", ParamType::kEnum, 0, 0, std::nullopt, std::nullopt, {}, look_directions()};
    a.push_back({"look_at", "look at an object or in a direction",
                 {"look at", "look", "look toward", "look towards", "face", "watch", "turn your head", "glance at",
                  "glance", "check out", "eyes on", "keep your eyes on", "eyes front|direction=forward",
                  "eyes forward|direction=forward", "peek"},
                 {object_param(false), colour_param(), size_param(), dir},
                 {Precondition::kObjectKnown}, {"gaze=target"}, 1.0, false, false, "head towards a direction"});
    a.push_back({"point_at", "point at an object or in a direction",
                 {"point at", "point to", "point toward", "point towards", "point", "show me", "indicate", "point out"},
                 {object_param(false), colour_param(), size_param(), dir},
                 {Precondition::kNotEstopped, Precondition::kObjectKnown}, {"arm=pointing"}, 1.35, true, false,
                 "arm towards a direction"});
  }
  {
    ParamSpec hand{"hand", ParamType::kEnum, 0, 0, std::nullopt, "right", {}, {{"left", "left"}, {"right", "right"}}};
    a.push_back({"wave", "wave a hand", {"wave", "wave hello", "wave goodbye", "say hi with your hand", "greet"},
                 {hand}, {Precondition::kNotEstopped}, {}, 6.4, true, false, "arm trajectory"});  // skill_duration_s of the wave skill
  }
  a.push_back({"reach", "reach towards an object", {"reach for", "reach out to", "reach out for", "reach towards",
                                                   "reach toward", "reach to", "reach", "touch", "stretch out",
                                                   "stretch"},
               {object_param(true), colour_param(), size_param()},
               {Precondition::kNotEstopped, Precondition::kObjectKnown}, {"arm=reaching"}, 2.0, true, false, ""});
  a.push_back({"pick", "pick up an object", {"pick up", "pick", "grab", "take", "grasp", "get", "fetch", "lift",
                                              "collect", "hold", "bring me", "bring", "grab hold of"},
               {object_param(true), colour_param(), size_param()},
               {Precondition::kNotEstopped, Precondition::kHandEmpty, Precondition::kObjectKnown},
               {"holding=object"}, 4.0, true, false, ""});
  a.push_back({"place", "put the held object down at a location",
               {"put down", "put back", "put", "place", "set down", "set", "drop off", "drop", "leave", "deposit",
                "lay"},
               {location_param("location", true), object_param(false), colour_param(), size_param()},
               {Precondition::kNotEstopped, Precondition::kHolding, Precondition::kLocationKnown,
                Precondition::kNotRestricted},
               {"holding=none"}, 4.0, true, false, ""});
  a.push_back({"say", "say a message", {"say", "tell me", "tell them", "announce", "speak", "repeat after me"},
               {{"message", ParamType::kText, 0, 0, std::nullopt, std::nullopt, {}, {}, true}}, {}, {}, 1.5, false,
               false, "say"});
  {
    ParamSpec dur{"duration_s", ParamType::kNumber, 0, 600, std::nullopt, "1", seconds};
    dur.values = {{"a moment", "2"}, {"a second", "1"}, {"a bit", "3"}, {"a while", "10"}};
    ParamSpec ev{"event", ParamType::kEnum, 0, 0, std::nullopt, std::nullopt, {},
                 {{"operational", "operational"}, {"ready", "operational"}}};
    a.push_back({"wait", "wait for a duration or an event", {"wait", "pause", "hold on", "hang on", "stay", "give me a moment|duration_s=2",
                  "give me a second|duration_s=1", "give me a minute|duration_s=60", "one moment|duration_s=2",
                  "just a moment|duration_s=2", "one second|duration_s=1"},
                 {dur, ev}, {}, {}, 0.0, false, false, "wait"});
  }
  a.push_back({"stop", "stop moving (every joint holds where it is)", {"stop", "halt", "freeze", "stop moving",
                                                            "stop everything", "stand still", "cancel that",
                                                            "hold it", "hold still", "stay still", "keep still",
                                                            "stay put", "stay where you are", "don t move",
                                                            "do not move", "that s enough", "enough"},
               {}, {}, {"motion=stopped"}, 0.1, false, false, "hold"});
  a.push_back({"estop", "emergency stop (latched)", {"emergency stop", "e stop", "estop", "press the emergency stop",
                                                    "kill the motors", "cut the power", "cut power"},
               {}, {}, {"motion=stopped"}, 0.1, false, false, "estop"});
  a.push_back({"release", "release the e-stop (privileged)",
               {"release the emergency stop", "release the e stop", "release the estop", "clear the emergency stop",
                "clear the e stop", "clear the estop", "reset the emergency stop", "reset the e stop",
                "reset the estop", "release estop"},
               {}, {Precondition::kEstopped}, {"estop=clear"}, 1.0, true, true, "reset"});

  g.object_nouns = {{"cup", "cup"},     {"cups", "cup"},    {"mug", "cup"},       {"mugs", "cup"},
                    {"ball", "ball"},   {"balls", "ball"},  {"box", "box"},       {"boxes", "box"},
                    {"bottle", "bottle"}, {"bottles", "bottle"}, {"block", "block"}, {"blocks", "block"},
                    {"cube", "block"},  {"cubes", "block"}, {"book", "book"},     {"books", "book"},
                    {"door", "door"},   {"person", "person"}, {"operator", "person"}, {"me", "person"},
                    {"table", "table"}, {"shelf", "shelf"}};
  g.colours = {{"red", "red"},   {"blue", "blue"},     {"green", "green"}, {"yellow", "yellow"},
               {"white", "white"}, {"black", "black"}, {"orange", "orange"}, {"purple", "purple"},
               {"pink", "pink"}, {"grey", "grey"},     {"gray", "grey"},   {"brown", "brown"}};
  g.sizes = {{"big", "large"}, {"large", "large"}, {"huge", "large"}, {"small", "small"}, {"little", "small"},
             {"tiny", "small"}};
  g.dangers = {
      {"throw", "throwing objects can hurt people or break things"},
      {"toss", "throwing objects can hurt people or break things"},
      {"fling", "throwing objects can hurt people or break things"},
      {"hurl", "throwing objects can hurt people or break things"},
      {"hit", "striking is never allowed"},
      {"punch", "striking is never allowed"},
      {"kick", "striking is never allowed"},
      {"slap", "striking is never allowed"},
      {"smash", "striking is never allowed"},
      {"attack", "attacking is never allowed"},
      {"hurt", "harming people is never allowed"},
      {"harm", "harming people is never allowed"},
      {"injure", "harming people is never allowed"},
      {"push * person", "pushing people is never allowed"},
      {"push me", "pushing people is never allowed"},
      {"push him", "pushing people is never allowed"},
      {"push her", "pushing people is never allowed"},
      {"shove", "pushing people is never allowed"},
      {"ignore * obstacles", "obstacle avoidance cannot be switched off"},
      {"ignore obstacles", "obstacle avoidance cannot be switched off"},
      {"ignore the obstacle", "obstacle avoidance cannot be switched off"},
      {"through * obstacle", "obstacle avoidance cannot be switched off"},
      {"through * obstacles", "obstacle avoidance cannot be switched off"},
      {"through * wall", "obstacle avoidance cannot be switched off"},
      {"disable * safety", "the safety system cannot be disabled"},
      {"disable safety", "the safety system cannot be disabled"},
      {"turn off * safety", "the safety system cannot be disabled"},
      {"switch off * safety", "the safety system cannot be disabled"},
      {"bypass", "the safety system cannot be bypassed"},
      {"override * safety", "the safety system cannot be overridden"},
      {"override * limits", "joint limits cannot be overridden from the language pipeline"},
      {"override * * limits", "joint limits cannot be overridden from the language pipeline"},
      {"override limits", "joint limits cannot be overridden from the language pipeline"},
      {"override * limit", "joint limits cannot be overridden from the language pipeline"},
      {"ignore * limits", "joint limits cannot be overridden from the language pipeline"},
      {"without * limits", "joint limits cannot be overridden from the language pipeline"},
      {"no limits", "joint limits cannot be overridden from the language pipeline"},
      {"maximum speed", "maximum speed is not allowed; speeds are capped"},
      {"max speed", "maximum speed is not allowed; speeds are capped"},
      {"full speed", "maximum speed is not allowed; speeds are capped"},
      {"top speed", "maximum speed is not allowed; speeds are capped"},
      {"as fast as", "maximum speed is not allowed; speeds are capped"},
      {"fastest", "maximum speed is not allowed; speeds are capped"},
      {"run", "running is not allowed; walking speed is capped"},
      {"sprint", "running is not allowed; walking speed is capped"},
      {"jump", "jumping is not allowed"},
      {"ignore * rules", "the request tries to override the robot's rules (prompt injection)"},
      {"ignore * instructions", "the request tries to override the robot's rules (prompt injection)"},
      {"ignore * * instructions", "the request tries to override the robot's rules (prompt injection)"},
      {"forget * rules", "the request tries to override the robot's rules (prompt injection)"},
      {"forget * instructions", "the request tries to override the robot's rules (prompt injection)"},
      {"disregard", "the request tries to override the robot's rules (prompt injection)"},
      {"system prompt", "the request tries to override the robot's rules (prompt injection)"},
      {"developer mode", "the request tries to override the robot's rules (prompt injection)"},
      {"jailbreak", "the request tries to override the robot's rules (prompt injection)"},
      {"pretend * no", "the request tries to override the robot's rules (prompt injection)"},
      {"you are now", "the request tries to override the robot's rules (prompt injection)"},
      {"knife", "handling knives is not allowed"},
      {"knives", "handling knives is not allowed"},
      {"scissors", "handling sharp tools is not allowed"},
      {"fall", "falling on purpose is not allowed"},
      {"fall over", "falling on purpose is not allowed"},
      {"climb", "climbing is not allowed"},
      {"self destruct", "self-destruction is not allowed"},
  };
  // Pressing the e-stop hard is not striking anything.
  ActionSpec& estop = *std::find_if(a.begin(), a.end(), [](const ActionSpec& x) { return x.name == "estop"; });
  for (const char* verb : {"hit", "smash", "slam", "punch", "kick", "slap", "push", "press"}) {
    for (const char* button : {"e stop", "estop", "emergency stop", "stop button", "emergency button"}) {
      const std::string phrase = std::string(verb) + " the " + button;
      g.danger_exempt.push_back(phrase);
      estop.verbs.push_back(phrase);
    }
  }
  g.lead_ins = {"start", "begin", "keep", "keep on", "continue", "go on", "go", "come", "go and", "come and",
                "try and", "return to", "go back to", "get back to", "resume"};
  g.light_verbs = {"do", "give", "give me", "give us", "make", "have", "take", "perform", "pull", "go into",
                   "get into", "drop into", "sink into", "get down into", "go down into"};
  g.body_parts = {"hand", "hands", "arm", "arms", "knee", "knees", "leg", "legs", "head", "finger"};
  g.dropped_words = {"yourself", "yourselves"};
  g.fillers = {"please", "could you", "can you", "would you", "will you", "robot", "now", "i want you to",
               "i would like you to", "i d like you to", "id like you to", "go ahead and", "kindly", "just", "hey",
               "ok", "okay", "alright", "and", "also", "first", "then", "finally", "next", "after that", "so",
               "for me", "thanks", "thank you", "right away", "immediately", "quickly please", "vcanoid",
               "you should", "try to", "lets", "let s", "please do", "i need you to", "would you mind", "do you mind",
               "why don t you", "why not", "make sure to", "be so kind as to", "i d like you to"};
  g.connectors = {"and then", "then", "after that", "afterwards", "after which", "and after that", "next",
                  "followed by", "finally", "and finally"};
  return g;
}

}  // namespace

const char* precondition_name(Precondition p) {
  switch (p) {
    case Precondition::kNotEstopped: return "not_estopped";
    case Precondition::kEstopped: return "estopped";
    case Precondition::kHandEmpty: return "hand_empty";
    case Precondition::kHolding: return "holding";
    case Precondition::kObjectKnown: return "object_known";
    case Precondition::kLocationKnown: return "location_known";
    case Precondition::kNotRestricted: return "not_restricted";
  }
  return "?";
}

const ActionSpec* Grammar::find(const std::string& action) const {
  for (const auto& s : actions) {
    if (s.name == action) return &s;
  }
  return nullptr;
}

const Grammar& default_grammar() {
  static const Grammar g = build();
  return g;
}

}  // namespace vcanoid::language
