#include "client/cloud_files.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace vantage::cli {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A scalar field of a binary record: its byte offset, size and type.
struct Field {
  std::string name;
  int offset = 0;
  int size = 4;
  char type = 'F';  // F float, I signed, U unsigned
};

double ReadScalar(const char* p, const Field& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    case 'I': {
      std::int64_t v = 0;
      std::memcpy(&v, p, f.size);
      const int shift = 64 - 8 * f.size;
      return static_cast<double>((v << shift) >> shift);
    }
    default: {
      std::uint64_t v = 0;
      std::memcpy(&v, p, f.size);
      return static_cast<double>(v);
    }
  }
}

Result<CloudFile> ReadPcd(std::ifstream& in, const std::string& path) {
  const auto bad = [&](const std::string& why) { return DataLoss("'" + path + "' is not a readable PCD file: " + why); };
  std::vector<std::string> names;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  CloudFile c;
  std::uint64_t points = 0;
  std::string data;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string key;
    s >> key;
    key = Lower(key);
    if (key == "fields") {
      for (std::string v; s >> v;) names.push_back(v);
    } else if (key == "size") {
      for (int v; s >> v;) sizes.push_back(v);
    } else if (key == "type") {
      for (char v; s >> v;) types.push_back(v);
    } else if (key == "count") {
      for (int v; s >> v;) counts.push_back(v);
    } else if (key == "width") {
      s >> c.width;
    } else if (key == "height") {
      s >> c.height;
    } else if (key == "points") {
      s >> points;
    } else if (key == "data") {
      s >> data;
      break;
    }
  }
  if (counts.empty()) counts.assign(names.size(), 1);
  if (names.empty() || sizes.size() != names.size() || types.size() != names.size() || counts.size() != names.size())
    return bad("FIELDS, SIZE, TYPE and COUNT do not match");
  if (points == 0) points = std::uint64_t{c.width} * c.height;
  if (points == 0 || points > (1u << 26)) return bad("POINTS is " + std::to_string(points));
  if (std::uint64_t{c.width} * c.height != points) c.width = static_cast<std::uint32_t>(points), c.height = 1;
  std::vector<Field> fields;
  int record = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    if (sizes[i] != 1 && sizes[i] != 2 && sizes[i] != 4 && sizes[i] != 8) return bad("field size " + std::to_string(sizes[i]));
    fields.push_back({names[i], record, sizes[i], types[i]});
    record += sizes[i] * counts[i];
  }
  int xyz[3] = {-1, -1, -1};
  int column[3] = {0, 0, 0};  // for ascii: the column of x, y, z
  for (int col = 0, i = 0; i < static_cast<int>(fields.size()); col += counts[i], ++i)
    for (int k = 0; k < 3; ++k)
      if (fields[i].name == std::string(1, "xyz"[k])) xyz[k] = i, column[k] = col;
  if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) return bad("no x y z fields");
  c.xyz_m.resize(points * 3);
  if (data == "binary") {
    std::vector<char> buf(points * record);
    if (!in.read(buf.data(), static_cast<std::streamsize>(buf.size()))) return bad("the data is truncated");
    for (std::uint64_t p = 0; p < points; ++p)
      for (int k = 0; k < 3; ++k) {
        const Field& f = fields[xyz[k]];
        c.xyz_m[3 * p + k] = static_cast<float>(ReadScalar(buf.data() + p * record + f.offset, f));
      }
  } else if (data == "ascii") {
    std::string line;
    for (std::uint64_t p = 0; p < points; ++p) {
      if (!std::getline(in, line)) return bad("the data is truncated");
      std::istringstream s(line);
      std::vector<std::string> cols;
      for (std::string v; s >> v;) cols.push_back(v);
      for (int k = 0; k < 3; ++k) {
        if (column[k] >= static_cast<int>(cols.size())) return bad("a short line in the data");
        c.xyz_m[3 * p + k] = Lower(cols[column[k]]) == "nan" ? NAN : std::strtof(cols[column[k]].c_str(), nullptr);
      }
    }
  } else {
    return bad("DATA '" + data + "' (only ascii and binary are read)");
  }
  return c;
}

Result<CloudFile> ReadPly(std::ifstream& in, const std::string& path) {
  const auto bad = [&](const std::string& why) { return DataLoss("'" + path + "' is not a readable PLY cloud: " + why); };
  std::string format;
  std::uint64_t vertices = 0;
  bool in_vertex = false, vertex_done = false;
  std::vector<Field> fields;
  int record = 0;
  for (std::string line; std::getline(in, line);) {
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "format") {
      s >> format;
    } else if (key == "element") {
      std::string name;
      s >> name;
      if (in_vertex) vertex_done = true;
      in_vertex = name == "vertex" && !vertex_done;
      if (in_vertex) s >> vertices;
      else if (!vertex_done) return bad("the vertex element must come first");
    } else if (key == "property" && in_vertex) {
      std::string type, name;
      s >> type >> name;
      if (type == "list") return bad("list properties in the vertex element");
      Field f;
      f.name = name;
      f.offset = record;
      if (type == "float" || type == "float32") f.size = 4, f.type = 'F';
      else if (type == "double" || type == "float64") f.size = 8, f.type = 'F';
      else if (type == "char" || type == "int8") f.size = 1, f.type = 'I';
      else if (type == "uchar" || type == "uint8") f.size = 1, f.type = 'U';
      else if (type == "short" || type == "int16") f.size = 2, f.type = 'I';
      else if (type == "ushort" || type == "uint16") f.size = 2, f.type = 'U';
      else if (type == "int" || type == "int32") f.size = 4, f.type = 'I';
      else if (type == "uint" || type == "uint32") f.size = 4, f.type = 'U';
      else return bad("property type '" + type + "'");
      record += f.size;
      fields.push_back(f);
    } else if (key == "end_header") {
      break;
    }
  }
  int xyz[3] = {-1, -1, -1};
  for (int i = 0; i < static_cast<int>(fields.size()); ++i)
    for (int k = 0; k < 3; ++k)
      if (fields[i].name == std::string(1, "xyz"[k])) xyz[k] = i;
  if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) return bad("no x y z vertex properties");
  if (vertices == 0 || vertices > (1u << 26)) return bad(std::to_string(vertices) + " vertices");
  CloudFile c;
  c.width = static_cast<std::uint32_t>(vertices);
  c.height = 1;
  c.xyz_m.resize(vertices * 3);
  if (format == "binary_little_endian") {
    std::vector<char> buf(vertices * record);
    if (!in.read(buf.data(), static_cast<std::streamsize>(buf.size()))) return bad("the data is truncated");
    for (std::uint64_t p = 0; p < vertices; ++p)
      for (int k = 0; k < 3; ++k)
        c.xyz_m[3 * p + k] = static_cast<float>(ReadScalar(buf.data() + p * record + fields[xyz[k]].offset, fields[xyz[k]]));
  } else if (format == "ascii") {
    for (std::uint64_t p = 0; p < vertices; ++p) {
      std::vector<double> v(fields.size());
      for (auto& x : v)
        if (!(in >> x)) return bad("the data is truncated");
      for (int k = 0; k < 3; ++k) c.xyz_m[3 * p + k] = static_cast<float>(v[xyz[k]]);
    }
  } else {
    return bad("format '" + format + "' (ascii and binary_little_endian are read)");
  }
  return c;
}

}  // namespace

Result<CloudFile> ReadCloudFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cloud file '" + path + "' does not exist or cannot be read");
  const std::string ext = Lower(path.size() >= 4 ? path.substr(path.size() - 4) : "");
  if (ext == ".pcd") return ReadPcd(in, path);
  if (ext == ".ply") return ReadPly(in, path);
  return InvalidArgument("'" + path + "': clouds are read from .pcd or .ply files");
}

}  // namespace vantage::cli
