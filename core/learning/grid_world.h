#pragma once
// The 2D grid world of dissertation sec. 6.3.1: an H-shaped target of known
// shape lies entirely under clutter (covered cells); an agent uncovers one of
// the 8 cells around it per action, and the belief over the target's pose is
// the discrete set of poses consistent with what has been uncovered.
//
// Choices the dissertation leaves open (documented in docs/learned-policies.md):
//  - World. A width x height grid (default 20 x 20) whose clutter is the
//    rectangle `occluded` (default the centred 10 x 10 block); every other
//    cell is visible, empty floor from the start, like the light cells of
//    Figure 6.3. The target lies entirely inside the clutter.
//  - Shape and poses. The H is two bars of `height` cells joined by a
//    crossbar in the middle row (default 3 x 5, 11 cells). A pose is
//    (x, y, rotation): the shape's cells rotated by rotation x 90 degrees
//    counter-clockwise, then shifted so their bounding box starts at (x, y).
//    The H is symmetric under a half turn, so two rotations give the same
//    footprint; poses are kept once per distinct footprint (the lowest
//    rotation), which is what "a single pose" at convergence can mean.
//  - Belief. A pose is consistent when it covers no cell uncovered as empty
//    and every cell uncovered as target (there is one target). The belief is
//    uniform over the consistent set; convergence is a set of size one.
//  - Agent and actions. Action a uncovers the neighbour at kActionOffsets[a]
//    and the agent moves into it (its location is always the last uncovered
//    cell; it can stand on an uncovered target cell). An action is valid
//    only if that neighbour is inside the grid and still covered.
//  - Moving across uncovered cells. Uncovered cells (floor, cleared clutter,
//    the found part of the target) are free to walk on, but walking is not
//    an action a policy chooses: when the agent has no valid action (boxed
//    in by its own cleared cells or the grid edge), it walks the shortest
//    8-connected path over uncovered cells to the nearest uncovered cell that
//    has a covered neighbour (ties: breadth-first order). These walking
//    steps are counted separately and are not actions to convergence.
//  - Starts. An agent starts on a floor cell next to the clutter (an
//    uncovered cell with a covered 8-neighbour).
//  - Step limit. An episode fails when `max_actions` uncoverings have not
//    converged the belief.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace vantage::learning {

struct Cell {
  int x = 0;
  int y = 0;
  friend bool operator==(const Cell&, const Cell&) = default;
};

// The 8-connected neighbourhood; action a uncovers agent + kActionOffsets[a].
inline constexpr int kNumActions = 8;
inline constexpr std::array<Cell, kNumActions> kActionOffsets = {
    Cell{1, 0}, Cell{1, 1}, Cell{0, 1}, Cell{-1, 1}, Cell{-1, 0}, Cell{-1, -1}, Cell{0, -1}, Cell{1, -1}};
const char* ActionName(int action);  // "E", "NE", "N", "NW", "W", "SW", "S", "SE" (y grows "north")

// The H: two vertical bars `height` cells tall, `width` cells apart
// (outer to outer), joined by a one-cell-thick crossbar at row height / 2.
struct HShape {
  int width = 3;
  int height = 5;
  Status Validate() const;
  // Cells of the unrotated shape, bounding box [0, width) x [0, height).
  std::vector<Cell> Cells() const;
};

struct Rect {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
  bool Contains(Cell c) const { return c.x >= x && c.x < x + width && c.y >= y && c.y < y + height; }
};

struct GridWorldConfig {
  int width = 20;
  int height = 20;
  HShape shape;
  Rect occluded{5, 5, 10, 10};  // the clutter: the centred 10 x 10 block of the default grid
  int max_actions = 50;         // step limit per episode (uncoverings), then failure
  Status Validate() const;
};

struct Pose {
  int x = 0;
  int y = 0;
  int rotation = 0;  // quarter turns counter-clockwise, 0..3
  friend bool operator==(const Pose&, const Pose&) = default;
};
std::string PoseName(const Pose& pose);  // "(x=3, y=4, rot=1)"

enum class CellState : std::uint8_t { kCovered, kEmpty, kTarget };

// The static part: geometry and the catalogue of distinct target poses.
// Immutable after Create, so one world serves many episodes and threads.
class GridWorld {
 public:
  static Result<GridWorld> Create(const GridWorldConfig& config);

  const GridWorldConfig& config() const { return config_; }
  int width() const { return config_.width; }
  int height() const { return config_.height; }
  int num_cells() const { return config_.width * config_.height; }
  bool InGrid(Cell c) const { return c.x >= 0 && c.x < config_.width && c.y >= 0 && c.y < config_.height; }
  int Index(Cell c) const { return c.y * config_.width + c.x; }
  Cell CellAt(int index) const { return {index % config_.width, index / config_.width}; }

  // Every distinct footprint of the shape inside the grid.
  int num_poses() const { return static_cast<int>(poses_.size()); }
  const Pose& pose(int i) const { return poses_[static_cast<size_t>(i)]; }
  const std::vector<int>& footprint(int i) const { return footprints_[static_cast<size_t>(i)]; }  // cell indices
  // The catalogue index of a pose, or NOT_FOUND (also for a rotation that
  // duplicates a lower one's footprint: ask for the canonical one).
  Result<int> PoseIndex(const Pose& pose) const;
  // Poses lying entirely in the clutter: the possible targets, and the
  // belief before the first action.
  const std::vector<int>& hidden_poses() const { return hidden_poses_; }
  // Cell states before any action: clutter covered, floor empty.
  const std::vector<CellState>& initial_cells() const { return initial_cells_; }
  // Floor cells with a covered 8-neighbour: where an agent may start.
  const std::vector<Cell>& start_cells() const { return start_cells_; }

 private:
  GridWorldConfig config_;
  std::vector<Pose> poses_;
  std::vector<std::vector<int>> footprints_;
  std::vector<int> hidden_poses_;
  std::vector<CellState> initial_cells_;
  std::vector<Cell> start_cells_;
};

struct StepOutcome {
  bool target = false;  // the uncovered cell belonged to the target
  int walk_steps = 0;   // cells walked afterwards because the agent was boxed in
};

// The dynamic part of one episode: uncovered cells, agent, consistent poses.
// Holds a reference to its world, which must outlive it.
class GridState {
 public:
  // INVALID_ARGUMENT when truth_pose is not a hidden pose or start is not an
  // uncovered cell.
  static Result<GridState> Create(const GridWorld& world, int truth_pose, Cell start);

  const GridWorld& world() const { return *world_; }
  Cell agent() const { return agent_; }
  int truth_pose() const { return truth_; }
  CellState cell(int index) const { return cells_[static_cast<size_t>(index)]; }
  CellState cell(Cell c) const { return cells_[static_cast<size_t>(world_->Index(c))]; }
  const std::vector<CellState>& cells() const { return cells_; }
  // Catalogue indices of the poses consistent with the uncovered cells.
  const std::vector<int>& candidates() const { return candidates_; }
  bool Converged() const { return candidates_.size() == 1; }
  int actions() const { return actions_; }
  int walk_steps() const { return walk_steps_; }
  bool AtStepLimit() const { return actions_ >= world_->config().max_actions; }

  bool IsValid(int action) const;
  std::vector<int> ValidActions() const;  // ascending action index
  Cell Target(int action) const;          // the cell the action would uncover
  // Uncovers the cell of `action`, prunes the pose set, moves the agent into
  // the cell and, if it is then boxed in, walks it to the nearest frontier.
  // INVALID_ARGUMENT for an invalid action; FAILED_PRECONDITION after
  // convergence. On error nothing changes.
  Result<StepOutcome> Step(int action);

 private:
  GridState(const GridWorld& world, int truth, Cell start);
  void Prune(int cell_index, bool target);
  int WalkToFrontier();

  const GridWorld* world_;
  int truth_;
  Cell agent_;
  std::vector<CellState> cells_;
  std::vector<std::uint8_t> in_truth_;  // per cell: covered by the true pose
  std::vector<int> candidates_;
  int actions_ = 0;
  int walk_steps_ = 0;
};

}  // namespace vantage::learning
