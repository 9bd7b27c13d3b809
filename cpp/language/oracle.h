// The oracle (DESIGN §3): whether a sequence of world states carries a command out.
//
// Noun phrases denote objects in the initial state: a noun keeps the objects of that shape, a
// colour or size filters them, a relation keeps the objects that stand in it to some object of
// its landmark phrase. Verbs are judged on their clause's segment of the trajectory; `seq` clause by
// clause, each segment starting at the state where the previous clause was first satisfied. A
// noun phrase that denotes several objects is satisfied through any one of them.
//
// The oracle is incremental: `start` gives the progress at the first state, `advance` the progress
// at a child state from its parent's, so the planner judges each new tree node in O(1) states.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "language/command.h"
#include "world/world.h"

namespace langrrt {

/// The oracle's thresholds, each with the predicate it belongs to (metres, hull to hull unless said).
struct OracleThresholds {
  double approach_distance = 0.3;   ///< approach X: the robot ends within this of X
  double touch_distance = 0.01;     ///< touch X: the robot ends within this of X (contact)
  double leave_distance = 1.0;      ///< leave X: the robot ends at least this far from X
  double move_distance = 0.3;       ///< push/carry X: X's centre moves at least this, and
                                    ///< with towards/away from Y, X-Y distance changes by it
  double near_distance = 0.6;       ///< relation near: within this of the landmark
  double relation_cone_deg = 40.0;  ///< left of / above ...: direction landmark→object within
                                    ///< this many degrees of the relation's axis (10° margin
                                    ///< either side of the diagonals, so no pair is in two)
};

/// The thresholds every Oracle reads: the defaults above, for the whole process. They change only
/// through setOracleThresholds, which exists so that the regression suite can show that a changed
/// threshold moves its goldens (never called while a plan runs; not thread-safe).
const OracleThresholds& oracleThresholds();
void setOracleThresholds(const OracleThresholds& t);

/// Where a trajectory stands with respect to a command.
struct OracleProgress {
  int clause = 0;                               ///< index of the clause being worked on
  bool satisfied = false;                       ///< all clauses done
  std::uint64_t held_mask = 0;                  ///< objects held at some state of this segment
  std::shared_ptr<const WorldState> segment_start;  ///< the state this clause's segment began at
};

/// The oracle's verdict on a whole state sequence.
struct Verdict {
  bool satisfied = false;
  int clause = 0;          ///< clauses satisfied (== number of clauses when satisfied)
  int clauses = 0;         ///< clauses in the command
  std::string reason;      ///< why the current clause fails at the last state ("" when satisfied)
};

class Oracle {
 public:
  /// Compiles `tree` (an s-expression) against `world`; referents are resolved in `initial`.
  Oracle(const World& world, const std::string& tree, const WorldState& initial);

  OracleProgress start(const WorldState& s0) const;
  OracleProgress advance(const OracleProgress& parent, const WorldState& s) const;
  Verdict judge(const std::vector<WorldState>& states) const;

  /// Object indices a noun phrase (an s-expression) denotes in the initial state.
  std::vector<int> resolve(const std::string& np) const;
  int clauseCount() const { return static_cast<int>(clauses_.size()); }

 private:
  struct Clause {
    std::string verb;
    std::vector<int> patients;      ///< what the patient phrase denotes
    std::string patient_text;       ///< "the red ball"
    std::string preposition;        ///< "", "towards" or "away_from"
    std::vector<int> landmarks;     ///< what the destination phrase denotes
    std::string landmark_text;
  };
  std::vector<int> denote(const CommandNode& np) const;
  bool holds(const Clause& c, const WorldState& start, const WorldState& end, std::uint64_t held) const;
  std::string explain(const Clause& c, const WorldState& start, const WorldState& end, std::uint64_t held) const;
  double robotDistance(const WorldState& s, int i) const;
  double objectDistance(const WorldState& s, int a, int b) const;
  std::uint64_t heldBits(const WorldState& s) const;

  const World& world_;             ///< the world (not owned; outlives the oracle)
  WorldState initial_;             ///< where noun phrases are resolved
  std::vector<Clause> clauses_;    ///< the command's sentences in order
};

}  // namespace langrrt
