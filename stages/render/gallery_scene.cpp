#include "stages/render/gallery_scene.h"

#include <algorithm>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <glm/common.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"

namespace sylva::render {

namespace fs = std::filesystem;

namespace {

struct Token {
  std::string text;
  int column = 0;  // 1-based
};

struct Cell {
  std::string row, column;
  std::vector<std::string> meshes;  // finest LOD first, as written
  int line = 0;
  int mesh_column = 0;
};

// Blank-separated tokens of one line, double quotes grouping blanks; `#` outside quotes
// starts a comment.
std::vector<Token> tokenize(const std::string& line, const std::string& file, int line_no) {
  std::vector<Token> out;
  size_t i = 0;
  while (i < line.size()) {
    char c = line[i];
    if (c == ' ' || c == '\t' || c == '\r') {
      ++i;
      continue;
    }
    if (c == '#') break;
    Token t;
    t.column = static_cast<int>(i) + 1;
    if (c == '"') {
      size_t end = line.find('"', i + 1);
      if (end == std::string::npos)
        throw InputError(SourceLoc{file, line_no, t.column}, "unterminated quote");
      t.text = line.substr(i + 1, end - i - 1);
      i = end + 1;
      if (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r' && line[i] != '#')
        throw InputError(SourceLoc{file, line_no, static_cast<int>(i) + 1},
                         "expected a blank after the closing quote");
    } else {
      size_t end = line.find_first_of(" \t\r#", i);
      if (end == std::string::npos) end = line.size();
      t.text = line.substr(i, end - i);
      i = end;
    }
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<Cell> parse_list(const fs::path& list_file) {
  const std::string file = list_file.string();
  const std::vector<std::string> lines = split(read_file(list_file), '\n');
  std::vector<Cell> cells;
  std::map<std::pair<std::string, std::string>, int> seen;  // (row, column) → line
  for (size_t n = 0; n < lines.size(); ++n) {
    const int line_no = static_cast<int>(n) + 1;
    std::vector<Token> tokens = tokenize(lines[n], file, line_no);
    if (tokens.empty()) continue;
    if (tokens.size() < 3)
      throw InputError(SourceLoc{file, line_no, tokens.back().column},
                       "expected ROW COLUMN MESH.glb [COARSER_LOD.glb ...], got " +
                           std::to_string(tokens.size()) + " field" + (tokens.size() == 1 ? "" : "s"));
    for (const Token& t : tokens)
      if (t.text.empty()) throw InputError(SourceLoc{file, line_no, t.column}, "empty field");
    Cell c;
    c.row = tokens[0].text;
    c.column = tokens[1].text;
    c.line = line_no;
    c.mesh_column = tokens[2].column;
    for (size_t k = 2; k < tokens.size(); ++k) c.meshes.push_back(tokens[k].text);
    auto [it, fresh] = seen.emplace(std::make_pair(c.row, c.column), line_no);
    if (!fresh)
      throw InputError(SourceLoc{file, line_no, tokens[0].column},
                       "row '" + c.row + "', column '" + c.column + "' already given on line " +
                           std::to_string(it->second));
    cells.push_back(std::move(c));
  }
  if (cells.empty())
    throw InputError(SourceLoc{file, 1, 0}, "no cells (expected lines ROW COLUMN MESH.glb ...)");
  return cells;
}

// Labels in order of first appearance.
std::vector<std::string> ordered(const std::vector<Cell>& cells, std::string Cell::*label) {
  std::vector<std::string> out;
  for (const Cell& c : cells)
    if (std::find(out.begin(), out.end(), c.*label) == out.end()) out.push_back(c.*label);
  return out;
}
size_t index_of(const std::vector<std::string>& v, const std::string& s) {
  return static_cast<size_t>(std::find(v.begin(), v.end(), s) - v.begin());
}

struct Box {
  glm::vec3 min{std::numeric_limits<float>::max()}, max{-std::numeric_limits<float>::max()};
  void add(const glm::vec3& p) { min = glm::min(min, p), max = glm::max(max, p); }
  bool empty() const { return min.x > max.x; }
};

// Cell centres along one axis: each slot `sizes[i]` wide, `gap` between slots, centred at 0.
std::vector<double> slot_centres(const std::vector<double>& sizes, double gap) {
  std::vector<double> centres;
  double x = 0;
  for (size_t i = 0; i < sizes.size(); ++i) {
    if (i > 0) x += gap;
    centres.push_back(x + sizes[i] / 2);
    x += sizes[i];
  }
  for (double& c : centres) c -= x / 2;
  return centres;
}

RenderMesh ground_mesh(double x0, double x1, double z0, double z1) {
  RenderMesh rm;
  rm.mesh.name = "ground";
  MeshPrimitive p;
  p.material = "terrain";
  const float a = float(x0), b = float(x1), c = float(z0), d = float(z1);
  p.positions = {{a, 0, d}, {b, 0, d}, {b, 0, c}, {a, 0, c}};
  p.normals.assign(4, glm::vec3(0, 1, 0));
  p.tangents.assign(4, glm::vec4(1, 0, 0, 1));
  // uv in metres / 4, as the terrain tiles, so the soil texture keeps its scale
  for (const glm::vec3& v : p.positions) p.uvs.emplace_back(v.x * 0.25f, v.z * 0.25f);
  p.indices = {0, 1, 2, 0, 2, 3};  // counter-clockwise seen from above
  rm.mesh.primitives.push_back(std::move(p));
  return rm;
}

}  // namespace

RenderScene make_gallery_scene(const fs::path& list_file) {
  const std::string file = list_file.string();
  const std::vector<Cell> cells = parse_list(list_file);
  const fs::path dir = list_file.parent_path();
  RenderScene s;
  s.name = "gallery:" + file;

  // ---- meshes: one pooled mesh per LOD per cell; the tree's box over all its LODs
  std::vector<std::vector<uint32_t>> cell_lods(cells.size());
  std::vector<Box> boxes(cells.size());
  for (size_t k = 0; k < cells.size(); ++k) {
    const Cell& c = cells[k];
    const SourceLoc at{file, c.line, c.mesh_column};
    for (size_t l = 0; l < c.meshes.size(); ++l) {
      const fs::path path = dir / c.meshes[l];
      std::error_code ec;
      if (!fs::is_regular_file(path, ec))
        throw InputError(at, "no mesh file '" + path.string() + "' (paths are relative to the list file)");
      RenderMesh rm;
      try {
        rm.mesh = read_mesh_glb(path);
      } catch (const InputError& e) {
        throw InputError(at, "mesh '" + path.string() + "': " + e.what());
      }
      size_t vertices = 0;
      for (const MeshPrimitive& p : rm.mesh.primitives) {
        for (const glm::vec3& v : p.positions) boxes[k].add(v);
        vertices += p.positions.size();
      }
      if (vertices == 0) throw InputError(at, "mesh '" + path.string() + "' has no vertices");
      const auto sp = rm.mesh.extras.find("species");
      // the mesh stage records the species; other meshes take the row label
      rm.species = sp != rm.mesh.extras.end() && sp->is_string() ? sp->get<std::string>() : c.row;
      rm.mesh.name = c.row + "/" + c.column + "/lod" + std::to_string(l);
      cell_lods[k].push_back(static_cast<uint32_t>(s.meshes.size()));
      s.meshes.push_back(std::move(rm));
    }
  }

  // ---- layout: column widths and row depths from the largest footprint in each
  const std::vector<std::string> rows = ordered(cells, &Cell::row);
  const std::vector<std::string> columns = ordered(cells, &Cell::column);
  std::vector<double> width(columns.size(), 0), depth(rows.size(), 0);
  double largest = 0;
  for (size_t k = 0; k < cells.size(); ++k) {
    const glm::vec3 size = boxes[k].max - boxes[k].min;
    double& w = width[index_of(columns, cells[k].column)];
    double& d = depth[index_of(rows, cells[k].row)];
    w = std::max(w, double(size.x)), d = std::max(d, double(size.z));
    largest = std::max({largest, double(size.x), double(size.y), double(size.z)});
  }
  // One gap for the whole grid (not per cell), so small trees keep the spacing of big ones;
  // from the height too, so tall narrow trees (poplars) do not stand like a hedge.
  const double gap = std::max(1.0, 0.25 * largest);
  const std::vector<double> xs = slot_centres(width, gap), zs = slot_centres(depth, gap);

  // ---- ground under the grid (the first batch, so the trees' batch index = cell index + 1)
  const double grid_x = xs.back() + width.back() / 2, grid_z = zs.back() + depth.back() / 2;
  const double margin = std::max(10.0, 2 * std::max(2 * grid_x, 2 * grid_z));
  s.meshes.push_back(ground_mesh(-grid_x - margin, grid_x + margin, -grid_z - margin, grid_z + margin));
  DrawBatch ground;
  ground.kind = BatchKind::kTerrain;
  ground.lods = {static_cast<uint32_t>(s.meshes.size() - 1)};
  ground.world_from_object = {glm::mat4(1)};
  ground.instance_ids = {kTerrainIdBase};
  s.batches.push_back(std::move(ground));

  // ---- one tree instance per cell, its footprint centred in the cell, its lowest point at y 0
  Box trees;
  for (size_t k = 0; k < cells.size(); ++k) {
    const Box& b = boxes[k];
    const glm::vec3 centre = (b.min + b.max) * 0.5f;
    const glm::vec3 offset(float(xs[index_of(columns, cells[k].column)]) - centre.x, -b.min.y,
                           float(zs[index_of(rows, cells[k].row)]) - centre.z);
    DrawBatch tree;
    tree.kind = BatchKind::kTree;
    tree.lods = cell_lods[k];
    tree.world_from_object = {glm::translate(glm::mat4(1), offset)};
    tree.instance_ids = {static_cast<uint32_t>(k)};
    tree.casts_shadow = true;
    s.batches.push_back(std::move(tree));
    const float height = b.max.y - b.min.y;
    // the trunk stands at the mesh origin (the turtle's start)
    s.trunks.push_back({glm::vec3(offset.x, 0, offset.z), std::max(0.15f, 0.05f * height), height});
    trees.add(b.min + offset), trees.add(b.max + offset);
    log::debug("gallery cell ", k, " '", cells[k].row, "' / '", cells[k].column, "': x [",
               b.min.x + offset.x, ", ", b.max.x + offset.x, "] z [", b.min.z + offset.z, ", ",
               b.max.z + offset.z, "] height ", height);
  }
  // Scripts framing a camera on the grid read this line.
  log::info("gallery ", file, ": ", rows.size(), " rows x ", columns.size(), " columns, trees x [",
            trees.min.x, ", ", trees.max.x, "] y [", trees.min.y, ", ", trees.max.y, "] z [",
            trees.min.z, ", ", trees.max.z, "]");
  s.finalize();
  return s;
}

}  // namespace sylva::render
