// The guide: what steers the planner (DESIGN §5). Given a batch of (parent's guide state,
// observation at the child, move taken), it returns the children's guide states, their move
// proposals with a confidence, their stop probabilities and their likelihoods q. Guide states are
// opaque to the planner and shared between a node and nothing else: they split as the tree splits.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "world/map.h"
#include "language/oracle.h"
#include "world/robot.h"

namespace langrrt {

/// An opaque guide state (a hidden-state tensor, the oracle's progress, ...).
using GuideState = std::shared_ptr<const void>;

/// A move distribution: independent Gaussians over (forward, lateral, turn) and the chances of
/// the three gripper commands.
struct MoveProposal {
  std::array<double, 3> mean{0, 0, 0};
  std::array<double, 3> stddev{1, 1, 1};
  std::array<double, 3> gripper{1, 0, 0};  ///< keep, open, close
};

/// One query of a batch.
struct GuideQuery {
  const GuideState* parent = nullptr;   ///< the parent's guide state (null for the root)
  const WorldState* state = nullptr;    ///< the child's world state
  const uint8_t* observation = nullptr; ///< the child's observation (null unless the guide wants one)
  Move move;                            ///< the move that led to the child
  int clause = 0;                       ///< the clause the child works on
};

/// The guide's answer for one query.
struct GuideOutput {
  GuideState state;           ///< the child's guide state
  MoveProposal proposal;      ///< where to go next from the child
  double confidence = 0.0;    ///< chance the planner follows the proposal rather than RRT
  double stop = 0.0;          ///< chance the child completes its clause
  double likelihood = 1.0;    ///< q(child | parent), the node's weight in selection
};

class Guide {
 public:
  virtual ~Guide() = default;
  /// Whether queries need the observation rendered (the planner skips rendering otherwise).
  virtual bool needsObservation() const { return false; }
  /// Evaluates a batch; `out` is resized to the batch.
  virtual void evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) = 0;
};

/// Plain RRT: q = 1, confidence 0, never stops.
class NullGuide : public Guide {
 public:
  void evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) override;
};

/// RRT+Oracle: the oracle's progress as guide state; stop probability 1 exactly where the
/// node's clause is done, q = 1, no direction preference.
class OracleGuide : public Guide {
 public:
  explicit OracleGuide(const Oracle& oracle) : oracle_(oracle) {}
  void evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) override;

 private:
  const Oracle& oracle_;  ///< not owned
};

}  // namespace langrrt
