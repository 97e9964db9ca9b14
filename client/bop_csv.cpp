#include "client/bop_csv.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "client/proto_convert.h"

namespace vantage::cli {

int BopObjectId(const std::string& model, const std::vector<std::string>& model_names) {
  static const std::regex kBopName("obj_0*([1-9][0-9]*)");
  std::smatch m;
  if (std::regex_match(model, m, kBopName)) return std::stoi(m[1].str());
  const auto it = std::find(model_names.begin(), model_names.end(), model);
  return it == model_names.end() ? -1 : static_cast<int>(it - model_names.begin()) + 1;
}

Status AppendBopCsv(const std::string& path, int scene_id, int image_id, const v1::RecognizeResponse& response,
                    const std::vector<std::string>& model_names, double time_s) {
  std::error_code ec;
  const bool fresh = !std::filesystem::exists(path, ec) || std::filesystem::file_size(path, ec) == 0;
  std::ofstream f(path, std::ios::app);
  if (!f) return NotFound("--bop-csv: cannot write '" + path + "'");
  if (fresh) f << "scene_id,im_id,obj_id,score,R,t,time\n";
  char buf[512];
  for (const auto& d : response.detections()) {
    const int obj_id = BopObjectId(d.model(), model_names);
    if (obj_id < 0) return InvalidArgument("--bop-csv: detection of '" + d.model() + "', a model ListModels does not list");
    const Pose3 X_CM = FromProto(d.x_cm());
    const Mat3 R = X_CM.linear();
    const Vec3 t_mm = 1000.0 * X_CM.translation();
    std::snprintf(buf, sizeof buf, "%d,%d,%d,%.6f,%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f,%.4f %.4f %.4f,%.4f\n",
                  scene_id, image_id, obj_id, d.score(), R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                  R(2, 1), R(2, 2), t_mm.x(), t_mm.y(), t_mm.z(), time_s);
    f << buf;
  }
  return f.good() ? Status::Ok() : NotFound("--bop-csv: error while writing '" + path + "'");
}

}  // namespace vantage::cli
