#include "language/oracle.h"

#include <cmath>
#include <sstream>

#include "world/errors.h"

namespace langrrt {

namespace {

std::string meters(double d) {
  std::ostringstream os;
  os.precision(2);
  os << std::fixed << d << " m";
  return os.str();
}

// Unit axis of a directional relation (world frame, +y is up the map).
bool relationAxis(const std::string& rel, Vec2* axis) {
  if (rel == "left_of" || rel == "on_the_left_of") *axis = {-1, 0};
  else if (rel == "right_of" || rel == "on_the_right_of") *axis = {1, 0};
  else if (rel == "above" || rel == "top_of") *axis = {0, 1};
  else if (rel == "below" || rel == "bottom_of") *axis = {0, -1};
  else return false;
  return true;
}

OracleThresholds& mutableOracleThresholds() {
  static OracleThresholds thresholds;
  return thresholds;
}

}  // namespace

const OracleThresholds& oracleThresholds() { return mutableOracleThresholds(); }
void setOracleThresholds(const OracleThresholds& t) { mutableOracleThresholds() = t; }

Oracle::Oracle(const World& world, const std::string& tree, const WorldState& initial)
    : world_(world), initial_(initial) {
  if (initial.objects.size() != world.map().objects.size()) throw InputError("oracle: state does not fit the map");
  if (world.map().objects.size() > 64) throw InputError("oracle: at most 64 objects");
  const CommandNode root = parseCommandTree(tree);
  std::vector<const CommandNode*> sentences;
  if (root.word == "seq")
    for (const auto& s : root.children) sentences.push_back(&s);
  else
    sentences.push_back(&root);
  for (const CommandNode* s : sentences) {
    Clause c;
    c.verb = s->word;
    c.patients = denote(s->children[0]);
    c.patient_text = describe(s->children[0]);
    if (s->children.size() > 1) {
      c.preposition = s->children[1].word;
      c.landmarks = denote(s->children[1].children[0]);
      c.landmark_text = describe(s->children[1].children[0]);
    }
    clauses_.push_back(std::move(c));
  }
}

std::vector<int> Oracle::resolve(const std::string& np) const {
  CommandNode n = parseCommandTree("(approach " + np + ")");
  return denote(n.children[0]);
}

std::vector<int> Oracle::denote(const CommandNode& np) const {
  const Map& m = world_.map();
  const WordClass c = wordClass(np.word);
  std::vector<int> out;
  if (c == WordClass::Noun) {
    for (size_t i = 0; i < m.objects.size(); ++i)
      if (shapeName(m.objects[i].shape) == np.word) out.push_back(static_cast<int>(i));
    return out;
  }
  if (c == WordClass::Color || c == WordClass::Size) {
    for (int i : denote(np.children[0])) {
      const ObjectSpec& o = m.objects[i];
      if ((c == WordClass::Color && colorName(o.color) == np.word) || (c == WordClass::Size && sizeName(o.size) == np.word))
        out.push_back(i);
    }
    return out;
  }
  // A relation: objects of the first phrase standing in it to some object of the second.
  const std::vector<int> objs = denote(np.children[0]), lands = denote(np.children[1]);
  Vec2 axis;
  const bool directional = relationAxis(np.word, &axis);
  const double cos_cone = std::cos(oracleThresholds().relation_cone_deg * kPi / 180.0);
  for (int o : objs) {
    const Vec2 po{initial_.objects[o].pose.x, initial_.objects[o].pose.y};
    for (int l : lands) {
      if (l == o) continue;
      bool ok;
      if (directional) {
        const Vec2 d = po - Vec2{initial_.objects[l].pose.x, initial_.objects[l].pose.y};
        const double len = norm(d);
        ok = len > 1e-9 && dot(d, axis) / len >= cos_cone;
      } else {
        ok = objectDistance(initial_, o, l) <= oracleThresholds().near_distance;
      }
      if (ok) {
        out.push_back(o);
        break;
      }
    }
  }
  return out;
}

double Oracle::robotDistance(const WorldState& s, int i) const {
  const Polygon obj = world_.footprint(s, i);
  double best = 1e300;
  for (const Polygon& part : robotParts(s.robot.pose, s.robot.opening)) best = std::min(best, convexDistance(part, obj));
  return best;
}

double Oracle::objectDistance(const WorldState& s, int a, int b) const {
  return convexDistance(world_.footprint(s, a), world_.footprint(s, b));
}

std::uint64_t Oracle::heldBits(const WorldState& s) const {
  if (s.robot.holding < 0 || s.robot.holding_lid) return 0;
  return std::uint64_t{1} << s.robot.holding;
}

bool Oracle::holds(const Clause& c, const WorldState& st, const WorldState& en, std::uint64_t held) const {
  for (int x : c.patients) {
    const auto moved = [&] {
      return std::hypot(en.objects[x].pose.x - st.objects[x].pose.x, en.objects[x].pose.y - st.objects[x].pose.y);
    };
    const auto destination = [&] {
      if (c.preposition.empty()) return true;
      for (int y : c.landmarks) {
        if (y == x) continue;
        const double before = objectDistance(st, x, y), after = objectDistance(en, x, y);
        if (c.preposition == "towards" ? after <= before - oracleThresholds().move_distance : after >= before + oracleThresholds().move_distance) return true;
      }
      return false;
    };
    bool ok = false;
    if (c.verb == "approach") ok = robotDistance(en, x) <= oracleThresholds().approach_distance;
    else if (c.verb == "touch") ok = robotDistance(en, x) <= oracleThresholds().touch_distance;
    else if (c.verb == "grab") ok = en.robot.holding == x && !en.robot.holding_lid;
    else if (c.verb == "open") ok = en.objects[x].lid == Lid::Off;
    else if (c.verb == "leave") {
      const double d = robotDistance(en, x);
      ok = d >= oracleThresholds().leave_distance && d > robotDistance(st, x);
    } else if (c.verb == "push") ok = !(held & (std::uint64_t{1} << x)) && moved() >= oracleThresholds().move_distance && destination();
    else if (c.verb == "carry") ok = en.robot.holding == x && !en.robot.holding_lid && moved() >= oracleThresholds().move_distance && destination();
    if (ok) return true;
  }
  return false;
}

std::string Oracle::explain(const Clause& c, const WorldState& st, const WorldState& en, std::uint64_t held) const {
  if (c.patients.empty()) return "no object is " + c.patient_text;
  if (!c.preposition.empty() && c.landmarks.empty()) return "no object is " + c.landmark_text;
  const int x = c.patients.front();  // explain through the first referent
  const std::string& X = c.patient_text;
  const double moved = std::hypot(en.objects[x].pose.x - st.objects[x].pose.x, en.objects[x].pose.y - st.objects[x].pose.y);
  if (c.verb == "approach")
    return "the robot ends " + meters(robotDistance(en, x)) + " from " + X + ", needs at most " + meters(oracleThresholds().approach_distance);
  if (c.verb == "touch")
    return "the robot ends " + meters(robotDistance(en, x)) + " from " + X + ", needs contact (under " + meters(oracleThresholds().touch_distance) + ")";
  if (c.verb == "grab") return X + " is not held at the end";
  if (c.verb == "open") return X + "'s lid is " + (en.objects[x].lid == Lid::On ? "still on" : "not there (it has no lid)");
  if (c.verb == "leave") {
    const double d = robotDistance(en, x), d0 = robotDistance(st, x);
    if (d < oracleThresholds().leave_distance) return "the robot ends " + meters(d) + " from " + X + ", needs at least " + meters(oracleThresholds().leave_distance);
    return "the robot ends " + meters(d) + " from " + X + ", no farther than where it began (" + meters(d0) + ")";
  }
  if (c.verb == "push" && (held & (std::uint64_t{1} << x))) return X + " was held: pushing means not holding it";
  if (c.verb == "carry" && !(en.robot.holding == x && !en.robot.holding_lid)) return X + " is not held at the end";
  if (moved < oracleThresholds().move_distance) return X + " moved " + meters(moved) + ", needs " + meters(oracleThresholds().move_distance);
  if (!c.preposition.empty()) {
    const int y = c.landmarks.front() == x && c.landmarks.size() > 1 ? c.landmarks[1] : c.landmarks.front();
    const double before = objectDistance(st, x, y), after = objectDistance(en, x, y);
    return "the distance from " + X + " to " + c.landmark_text + " went from " + meters(before) + " to " + meters(after) +
           ", needs to " + (c.preposition == "towards" ? "fall" : "rise") + " by " + meters(oracleThresholds().move_distance);
  }
  return "not satisfied";
}

OracleProgress Oracle::start(const WorldState& s0) const {
  OracleProgress p;
  p.segment_start = std::make_shared<const WorldState>(s0);
  p.held_mask = heldBits(s0);
  // A clause may already hold in the very first state (approach when already near).
  while (p.clause < clauseCount() && holds(clauses_[p.clause], *p.segment_start, s0, p.held_mask)) {
    ++p.clause;
    p.held_mask = heldBits(s0);
  }
  p.satisfied = p.clause >= clauseCount();
  return p;
}

OracleProgress Oracle::advance(const OracleProgress& parent, const WorldState& s) const {
  if (parent.satisfied) return parent;
  OracleProgress p = parent;
  p.held_mask |= heldBits(s);
  while (p.clause < clauseCount() && holds(clauses_[p.clause], *p.segment_start, s, p.held_mask)) {
    ++p.clause;
    p.segment_start = std::make_shared<const WorldState>(s);
    p.held_mask = heldBits(s);
  }
  p.satisfied = p.clause >= clauseCount();
  return p;
}

Verdict Oracle::judge(const std::vector<WorldState>& states) const {
  if (states.empty()) throw InputError("states: expected at least one state");
  OracleProgress p = start(states.front());
  for (size_t i = 1; i < states.size(); ++i) p = advance(p, states[i]);
  Verdict v;
  v.satisfied = p.satisfied;
  v.clause = p.clause;
  v.clauses = clauseCount();
  if (!p.satisfied) {
    const std::string why = explain(clauses_[p.clause], *p.segment_start, states.back(), p.held_mask);
    v.reason = clauseCount() > 1 ? "clause " + std::to_string(p.clause + 1) + " (" + clauses_[p.clause].verb + " " +
                                       clauses_[p.clause].patient_text + "): " + why
                                 : why;
  }
  return v;
}

}  // namespace langrrt
