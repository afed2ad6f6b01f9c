// The declared action grammar: every action the language pipeline may
// produce, with typed parameters, preconditions, effects and an estimated
// duration. The interpreters, the validator, the LLM JSON schema and the
// speech grammar (JSGF) are all generated from this one table; nothing
// outside it can become a step.
//
//   action   parameters                                        skill today
//   stand    -                                                 pose stand
//   sit      -                                                 pose sit, if the robot has one
//   squat    -                                                 pose squat, if the robot has one
//   walk     distance_m 0..10 (1), direction enum, speed_m_s   none
//            0.05..2 (0.3, capped 0.5), destination location
//   turn     angle_deg 1..360 (90), direction left|right       none
//   look_at  object, colour, direction                          head towards a direction
//   point_at object, colour, direction                          arm towards a direction or object
//   wave     hand left|right (right)                           arm trajectory
//   reach    object, colour, size                              arm IK (console: reach X Y Z)
//   pick     object, colour, size                              none
//   place    location                                          none
//   say      message                                           console/TTS
//   wait     duration_s 0..600 (1) | event operational         wait
//   stop     -                                                 hold where it is
//   estop    -                                                 e-stop
//   release  -  (privileged: clears the e-stop)                 reset
//
// host/language/skills.h has what the host runs for each (and refuses
// objects, walking and grasping with a reason).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace vcanoid::language {

enum class ParamType { kNumber, kEnum, kObject, kColour, kSize, kLocation, kText };

struct Synonym {
  std::string phrase;  // what an operator says ("metres", "forwards")
  std::string value;   // canonical value ("m", "forward")
  double scale = 1.0;  // for units: multiplier to the canonical unit
};

struct ParamSpec {
  std::string name;  // carries its unit: distance_m, angle_deg
  ParamType type = ParamType::kText;
  double min = 0, max = 0;              // numbers: hard range
  std::optional<double> safety_cap;     // numbers: the safety filter caps here
  std::optional<std::string> default_value;
  std::vector<Synonym> units;           // numbers: units that introduce this parameter
  std::vector<Synonym> values;          // enums: allowed values and their wordings
  bool required = false;
};

enum class Precondition {
  kNotEstopped,     // the e-stop latch is clear
  kEstopped,        // the e-stop latch is set (release)
  kHandEmpty,       // holding nothing (pick)
  kHolding,         // holding something (place)
  kObjectKnown,     // the object is known or visible in the scene
  kLocationKnown,   // the location is a known one
  kNotRestricted,   // the destination is not restricted
};
const char* precondition_name(Precondition p);

struct ActionSpec {
  std::string name;
  std::string summary;
  // Phrases that start a clause for this action, longest wins; "turn around|angle_deg=180"
  // also sets parameters.
  std::vector<std::string> verbs;
  std::vector<ParamSpec> params;
  std::vector<Precondition> preconditions;
  std::vector<std::string> effects;  // "holding=object", "posture=standing"
  double base_duration_s = 1.0;      // estimated duration; walk/turn/wait add their own; for actions with a
                                     // skill, what skill_duration_s says (skills_test holds them together)
  bool significant = true;           // needs confirmation when confirmation is "significant"
  bool privileged = false;           // always needs confirmation
  std::string skill;                 // the host skill that runs it; "" = no skill exists yet
};

struct Grammar {
  std::vector<ActionSpec> actions;
  // Words that mean "these are the same thing" for every action.
  std::vector<Synonym> object_nouns;   // mug -> cup
  std::vector<Synonym> colours;
  std::vector<Synonym> sizes;
  // Dangerous intents, as phrases over normalised words; '*' matches any one word.
  struct Danger {
    std::string phrase;
    std::string reason;
  };
  std::vector<Danger> dangers;
  // Phrases that contain a dangerous one but are not dangerous ("hit the e stop").
  std::vector<std::string> danger_exempt;
  std::vector<std::string> fillers;     // "please", "could you"
  std::vector<std::string> connectors;  // "and then", "then", "after that"
  // General rules of how operators word a request, over every action:
  //  - lead_ins come before a verb and add nothing: "keep walking", "go and get", "start turning";
  //  - light_verbs turn an action's verb into a noun: "give me a wave", "do a squat", "take a look",
  //    "make a quarter turn", "do a 180", "take two steps back";
  //  - body_parts: "raise your left hand and wave" is a wave with the left hand, "bend your knees
  //    and squat" a squat;
  //  - dropped words mean nothing to any action ("turn yourself around").
  std::vector<std::string> lead_ins;
  std::vector<std::string> light_verbs;
  std::vector<std::string> body_parts;
  std::vector<std::string> dropped_words;

  const ActionSpec* find(const std::string& action) const;
};

// The one grammar of vcanoid.
const Grammar& default_grammar();

}  // namespace vcanoid::language
