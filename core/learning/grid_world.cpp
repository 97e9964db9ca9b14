#include "core/learning/grid_world.h"

#include <algorithm>
#include <deque>

namespace vantage::learning {
namespace {

constexpr int kQuarterTurns = 4;
constexpr int kMinShapeSide = 3;  // two bars and a gap: the smallest H

// Rotates a cell by a quarter turn counter-clockwise: (x, y) -> (-y, x).
Cell QuarterTurn(Cell c) { return {-c.y, c.x}; }

// The shape's cells after `rotation` quarter turns, shifted so the bounding
// box starts at (0, 0); sorted so equal footprints compare equal.
std::vector<Cell> RotatedShape(const std::vector<Cell>& shape, int rotation) {
  std::vector<Cell> cells = shape;
  for (int r = 0; r < rotation; ++r)
    for (Cell& c : cells) c = QuarterTurn(c);
  int min_x = cells.front().x, min_y = cells.front().y;
  for (const Cell& c : cells) min_x = std::min(min_x, c.x), min_y = std::min(min_y, c.y);
  for (Cell& c : cells) c.x -= min_x, c.y -= min_y;
  std::sort(cells.begin(), cells.end(), [](Cell a, Cell b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
  return cells;
}

Cell Extent(const std::vector<Cell>& cells) {
  Cell e{0, 0};
  for (const Cell& c : cells) e.x = std::max(e.x, c.x + 1), e.y = std::max(e.y, c.y + 1);
  return e;
}

}  // namespace

const char* ActionName(int action) {
  static constexpr const char* kNames[kNumActions] = {"E", "NE", "N", "NW", "W", "SW", "S", "SE"};
  return action >= 0 && action < kNumActions ? kNames[action] : "?";
}

Status HShape::Validate() const {
  if (width < kMinShapeSide || height < kMinShapeSide)
    return InvalidArgument("h shape: width and height must be >= " + std::to_string(kMinShapeSide) + " (got " +
                           std::to_string(width) + " x " + std::to_string(height) + ")");
  return Status::Ok();
}

std::vector<Cell> HShape::Cells() const {
  std::vector<Cell> cells;
  for (int y = 0; y < height; ++y) {
    cells.push_back({0, y});
    if (y == height / 2)
      for (int x = 1; x + 1 < width; ++x) cells.push_back({x, y});
    cells.push_back({width - 1, y});
  }
  return cells;
}

Status GridWorldConfig::Validate() const {
  VANTAGE_RETURN_IF_ERROR(shape.Validate());
  if (width <= 0 || height <= 0)
    return InvalidArgument("grid world: width and height must be > 0 (got " + std::to_string(width) + " x " +
                           std::to_string(height) + ")");
  if (occluded.width <= 0 || occluded.height <= 0 || occluded.x < 0 || occluded.y < 0 ||
      occluded.x + occluded.width > width || occluded.y + occluded.height > height)
    return InvalidArgument("grid world: the occluded rectangle must be non-empty and inside the grid");
  if (occluded.width == width && occluded.height == height)
    return InvalidArgument("grid world: the occluded rectangle must leave floor cells for the agent to start on");
  if (std::min(occluded.width, occluded.height) < std::min(shape.width, shape.height) ||
      std::max(occluded.width, occluded.height) < std::max(shape.width, shape.height))
    return InvalidArgument("grid world: the H does not fit in the occluded rectangle");
  if (max_actions <= 0) return InvalidArgument("grid world: max_actions must be > 0");
  return Status::Ok();
}

std::string PoseName(const Pose& p) {
  return "(x=" + std::to_string(p.x) + ", y=" + std::to_string(p.y) + ", rot=" + std::to_string(p.rotation) + ")";
}

Result<GridWorld> GridWorld::Create(const GridWorldConfig& config) {
  VANTAGE_RETURN_IF_ERROR(config.Validate());
  GridWorld w;
  w.config_ = config;
  const std::vector<Cell> shape = config.shape.Cells();
  // Distinct footprints: a rotation that reproduces a lower rotation's
  // (translated) footprint adds nothing.
  std::vector<std::vector<Cell>> rotations;
  std::vector<int> rotation_ids;
  for (int r = 0; r < kQuarterTurns; ++r) {
    std::vector<Cell> cells = RotatedShape(shape, r);
    if (std::find(rotations.begin(), rotations.end(), cells) != rotations.end()) continue;
    rotations.push_back(std::move(cells));
    rotation_ids.push_back(r);
  }
  for (size_t k = 0; k < rotations.size(); ++k) {
    const Cell extent = Extent(rotations[k]);
    for (int y = 0; y + extent.y <= config.height; ++y)
      for (int x = 0; x + extent.x <= config.width; ++x) {
        std::vector<int> fp;
        fp.reserve(rotations[k].size());
        for (const Cell& c : rotations[k]) fp.push_back(w.Index({x + c.x, y + c.y}));
        w.poses_.push_back({x, y, rotation_ids[k]});
        w.footprints_.push_back(std::move(fp));
      }
  }
  w.initial_cells_.assign(static_cast<size_t>(w.num_cells()), CellState::kEmpty);
  for (int i = 0; i < w.num_cells(); ++i)
    if (config.occluded.Contains(w.CellAt(i))) w.initial_cells_[static_cast<size_t>(i)] = CellState::kCovered;
  for (int p = 0; p < w.num_poses(); ++p) {
    const auto& fp = w.footprints_[static_cast<size_t>(p)];
    if (std::all_of(fp.begin(), fp.end(), [&](int i) { return w.initial_cells_[static_cast<size_t>(i)] == CellState::kCovered; }))
      w.hidden_poses_.push_back(p);
  }
  for (int i = 0; i < w.num_cells(); ++i) {
    if (w.initial_cells_[static_cast<size_t>(i)] != CellState::kEmpty) continue;
    const Cell c = w.CellAt(i);
    for (const Cell& d : kActionOffsets) {
      const Cell n{c.x + d.x, c.y + d.y};
      if (w.InGrid(n) && w.initial_cells_[static_cast<size_t>(w.Index(n))] == CellState::kCovered) {
        w.start_cells_.push_back(c);
        break;
      }
    }
  }
  if (w.hidden_poses_.empty()) return InvalidArgument("grid world: no pose of the H fits in the occluded rectangle");
  return w;
}

Result<int> GridWorld::PoseIndex(const Pose& pose) const {
  for (int i = 0; i < num_poses(); ++i)
    if (poses_[static_cast<size_t>(i)] == pose) return i;
  return NotFound("grid world: no catalogue pose " + PoseName(pose) +
                  " (outside the grid, or a rotation that repeats a lower one's footprint)");
}

// ---------------------------------------------------------------------------

GridState::GridState(const GridWorld& world, int truth, Cell start)
    : world_(&world), truth_(truth), agent_(start), cells_(world.initial_cells()), candidates_(world.hidden_poses()) {
  in_truth_.assign(static_cast<size_t>(world.num_cells()), 0);
  for (int i : world.footprint(truth)) in_truth_[static_cast<size_t>(i)] = 1;
}

Result<GridState> GridState::Create(const GridWorld& world, int truth_pose, Cell start) {
  const auto& hidden = world.hidden_poses();
  if (std::find(hidden.begin(), hidden.end(), truth_pose) == hidden.end())
    return InvalidArgument("grid state: truth pose " + std::to_string(truth_pose) +
                           " is not a pose hidden under the clutter");
  if (!world.InGrid(start) || world.initial_cells()[static_cast<size_t>(world.Index(start))] != CellState::kEmpty)
    return InvalidArgument("grid state: the start (" + std::to_string(start.x) + ", " + std::to_string(start.y) +
                           ") is not an uncovered cell of the grid");
  return GridState(world, truth_pose, start);
}

Cell GridState::Target(int action) const {
  const Cell d = kActionOffsets[static_cast<size_t>(action)];
  return {agent_.x + d.x, agent_.y + d.y};
}

bool GridState::IsValid(int action) const {
  if (action < 0 || action >= kNumActions) return false;
  const Cell t = Target(action);
  return world_->InGrid(t) && cell(t) == CellState::kCovered;
}

std::vector<int> GridState::ValidActions() const {
  std::vector<int> valid;
  for (int a = 0; a < kNumActions; ++a)
    if (IsValid(a)) valid.push_back(a);
  return valid;
}

// Consistency after one more uncovered cell (sec. 6.3.1: the pose set is
// pruned by the state of the environment): a target cell keeps the poses
// covering it, an empty cell keeps the poses not covering it.
void GridState::Prune(int cell_index, bool target) {
  std::vector<int> kept;
  kept.reserve(candidates_.size());
  for (int p : candidates_) {
    const auto& fp = world_->footprint(p);
    const bool covers = std::find(fp.begin(), fp.end(), cell_index) != fp.end();
    if (covers == target) kept.push_back(p);
  }
  candidates_ = std::move(kept);
}

// Breadth-first search over uncovered cells (8-connected) from the agent to
// the nearest uncovered cell with a covered neighbour; returns the path
// length, 0 if there is none (everything uncovered).
int GridState::WalkToFrontier() {
  const int n = world_->num_cells();
  std::vector<int> dist(static_cast<size_t>(n), -1);
  std::deque<int> queue;
  const int start = world_->Index(agent_);
  dist[static_cast<size_t>(start)] = 0;
  queue.push_back(start);
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    const Cell c = world_->CellAt(i);
    bool frontier = false;
    for (const Cell& d : kActionOffsets) {
      const Cell nb{c.x + d.x, c.y + d.y};
      if (!world_->InGrid(nb)) continue;
      const int j = world_->Index(nb);
      if (cells_[static_cast<size_t>(j)] == CellState::kCovered) {
        frontier = true;
      } else if (dist[static_cast<size_t>(j)] < 0) {
        dist[static_cast<size_t>(j)] = dist[static_cast<size_t>(i)] + 1;
        queue.push_back(j);
      }
    }
    if (frontier) {
      agent_ = c;
      return dist[static_cast<size_t>(i)];
    }
  }
  return 0;
}

Result<StepOutcome> GridState::Step(int action) {
  if (Converged()) return FailedPrecondition("grid state: the belief has already converged");
  if (!IsValid(action))
    return InvalidArgument("grid state: action " + std::to_string(action) + " (" + ActionName(action) +
                           ") does not uncover a covered cell inside the grid");
  const Cell t = Target(action);
  const int i = world_->Index(t);
  StepOutcome out;
  out.target = in_truth_[static_cast<size_t>(i)] != 0;
  cells_[static_cast<size_t>(i)] = out.target ? CellState::kTarget : CellState::kEmpty;
  Prune(i, out.target);
  agent_ = t;
  ++actions_;
  if (!Converged() && ValidActions().empty()) {
    out.walk_steps = WalkToFrontier();
    walk_steps_ += out.walk_steps;
  }
  return out;
}

}  // namespace vantage::learning
