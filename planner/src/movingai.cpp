// MovingAI 3D map and scenario readers: strict line-by-line parsing, every error naming the
// file, the line and the rule broken.
#include "skylane/planner/movingai.hpp"

#include <fstream>
#include <sstream>

namespace skylane::planner {
namespace {

Error fail(const std::string& path, int line, const std::string& what) {
  return Error{path + ":" + std::to_string(line) + ": " + what};
}

// True when only whitespace remains in the stream.
bool at_end(std::istringstream& in) {
  in >> std::ws;
  return in.eof();
}

}  // namespace

Result<VoxelGrid> read_movingai_map(const std::string& path) {
  std::ifstream f(path);
  if (!f) return Error{path + ": cannot open the map file"};
  std::string line;
  int ln = 1;
  if (!std::getline(f, line)) return fail(path, ln, "empty file, expected 'voxel X Y Z'");
  std::istringstream head(line);
  std::string tag;
  long long nx = 0, ny = 0, nz = 0;
  if (!(head >> tag >> nx >> ny >> nz) || tag != "voxel" || !at_end(head))
    return fail(path, ln, "expected 'voxel X Y Z', got '" + line + "'");
  if (nx <= 0 || ny <= 0 || nz <= 0 || nx * ny * nz > (1LL << 31))
    return fail(path, ln, "map size must be positive and at most 2^31 voxels");
  VoxelGrid g(static_cast<int>(nx), static_cast<int>(ny), static_cast<int>(nz), 1.0);
  while (std::getline(f, line)) {
    ++ln;
    std::istringstream in(line);
    if (at_end(in)) continue;
    long long x = 0, y = 0, z = 0;
    if (!(in >> x >> y >> z) || !at_end(in))
      return fail(path, ln, "expected 'x y z' (three integers), got '" + line + "'");
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz)
      return fail(path, ln,
                  "voxel (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                      std::to_string(z) + ") outside the map");
    g.set_blocked(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
  }
  return g;
}

Result<MovingAiScenario> read_movingai_scenario(const std::string& path) {
  std::ifstream f(path);
  if (!f) return Error{path + ": cannot open the scenario file"};
  MovingAiScenario s;
  std::string line;
  int ln = 1;
  if (!std::getline(f, line)) return fail(path, ln, "empty file, expected 'version 1'");
  {
    std::istringstream in(line);
    std::string tag;
    int version = 0;
    if (!(in >> tag >> version) || tag != "version" || version != 1 || !at_end(in))
      return fail(path, ln, "expected 'version 1', got '" + line + "'");
  }
  ++ln;
  if (!std::getline(f, line)) return fail(path, ln, "missing the map file name");
  {
    std::istringstream in(line);
    if (!(in >> s.map_name)) return fail(path, ln, "missing the map file name");
  }
  while (std::getline(f, line)) {
    ++ln;
    std::istringstream in(line);
    if (at_end(in)) continue;
    MovingAiProblem p;
    if (!(in >> p.start.x >> p.start.y >> p.start.z >> p.goal.x >> p.goal.y >> p.goal.z >>
          p.optimal_length >> p.ratio) ||
        !at_end(in))
      return fail(path, ln, "expected 'sx sy sz gx gy gz optimal ratio', got '" + line + "'");
    if (p.optimal_length < 0) return fail(path, ln, "optimal_length must be >= 0");
    s.problems.push_back(p);
  }
  return s;
}

}  // namespace skylane::planner
