#include "libmap/io/calibration.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include "libmap/core/files.h"

namespace vmap {
namespace {

std::string At(const std::string& origin, const YAML::Mark& mark) {
  if (mark.line < 0) return origin;
  return origin + ":" + std::to_string(mark.line + 1);
}

StatusOr<std::vector<double>> ReadMatrix(const YAML::Node& node, const std::string& key,
                                         const std::string& origin, int* rows, int* cols) {
  const YAML::Node m = node[key];
  if (!m) return InvalidArgument(origin + ": missing '" + key + "'");
  if (!m.IsMap()) return InvalidArgument(At(origin, m.Mark()) + ": '" + key + "' must be a map with rows, cols, data");
  const YAML::Node data = m["data"];
  if (!data || !data.IsSequence()) {
    return InvalidArgument(At(origin, m.Mark()) + ": '" + key + "' has no 'data' list");
  }
  std::vector<double> values;
  for (const auto& v : data) {
    try {
      values.push_back(v.as<double>());
    } catch (const YAML::Exception&) {
      return InvalidArgument(At(origin, v.Mark()) + ": '" + key + "' data holds a non-number");
    }
    if (!std::isfinite(values.back())) {
      return InvalidArgument(At(origin, v.Mark()) + ": '" + key + "' data holds a non-finite number");
    }
  }
  try {
    *rows = m["rows"] ? m["rows"].as<int>() : -1;
    *cols = m["cols"] ? m["cols"].as<int>() : -1;
  } catch (const YAML::Exception&) {
    return InvalidArgument(At(origin, m.Mark()) + ": '" + key + "' rows/cols must be integers");
  }
  if (*rows >= 0 && *cols >= 0 && size_t(*rows) * size_t(*cols) != values.size()) {
    return InvalidArgument(At(origin, m.Mark()) + ": '" + key + "' is " + std::to_string(*rows) +
                           "x" + std::to_string(*cols) + " but data has " +
                           std::to_string(values.size()) + " values");
  }
  return values;
}

StatusOr<int> ReadPositiveInt(const YAML::Node& root, const std::string& key, const std::string& origin) {
  const YAML::Node n = root[key];
  if (!n) return InvalidArgument(origin + ": missing '" + key + "'");
  int v = 0;
  try {
    v = n.as<int>();
  } catch (const YAML::Exception&) {
    return InvalidArgument(At(origin, n.Mark()) + ": '" + key + "' must be an integer");
  }
  if (v <= 0 || v > 100000) return InvalidArgument(At(origin, n.Mark()) + ": '" + key + "' must be positive");
  return v;
}

}  // namespace

StatusOr<Camera> ParseCameraYaml(const std::string& text_in, const std::string& origin) {
  std::string text = text_in;
  // OpenCV writes the directive "%YAML:1.0", which is not YAML 1.2; keep the line numbering.
  if (text.rfind("%YAML:", 0) == 0) text[0] = '#';
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    return InvalidArgument(At(origin, e.mark) + ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) return InvalidArgument(origin + ": expected a YAML map of calibration keys");

  Camera cam;
  VMAP_ASSIGN_OR_RETURN(cam.width, ReadPositiveInt(root, "image_width", origin));
  VMAP_ASSIGN_OR_RETURN(cam.height, ReadPositiveInt(root, "image_height", origin));
  int rows = -1, cols = -1;
  VMAP_ASSIGN_OR_RETURN(const std::vector<double> k, ReadMatrix(root, "camera_matrix", origin, &rows, &cols));
  const std::string kat = At(origin, root["camera_matrix"].Mark());
  if (k.size() != 9 || (rows >= 0 && rows != 3)) return InvalidArgument(kat + ": camera_matrix must be 3x3");
  if (k[0] <= 0 || k[4] <= 0) return InvalidArgument(kat + ": camera_matrix focal lengths must be positive");
  if (k[1] != 0.0) return InvalidArgument(kat + ": camera_matrix has a non-zero skew, which vmap does not model");
  if (k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0) {
    return InvalidArgument(kat + ": camera_matrix must have the form [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  cam.fx = k[0];
  cam.cx = k[2];
  cam.fy = k[4];
  cam.cy = k[5];

  if (root["distortion_model"]) {
    const std::string model = root["distortion_model"].as<std::string>("");
    if (model != "plumb_bob" && model != "rational_polynomial" && model != "radtan") {
      return InvalidArgument(At(origin, root["distortion_model"].Mark()) + ": distortion_model '" +
                             model + "' is not supported (plumb_bob or rational_polynomial)");
    }
  }
  if (root["distortion_coefficients"]) {
    VMAP_ASSIGN_OR_RETURN(cam.distortion,
                          ReadMatrix(root, "distortion_coefficients", origin, &rows, &cols));
    const size_t n = cam.distortion.size();
    if (n != 0 && n != 4 && n != 5 && n != 8) {
      return InvalidArgument(At(origin, root["distortion_coefficients"].Mark()) +
                             ": distortion_coefficients must have 0, 4, 5 or 8 values, not " +
                             std::to_string(n));
    }
    bool all_zero = true;
    for (double d : cam.distortion) all_zero = all_zero && d == 0.0;
    if (all_zero) cam.distortion.clear();
  }
  if (root["camera_name"]) cam.name = root["camera_name"].as<std::string>("");
  return cam;
}

StatusOr<Camera> LoadCameraYaml(const std::filesystem::path& path) {
  VMAP_ASSIGN_OR_RETURN(const std::string text, ReadFileBytes(path));
  return ParseCameraYaml(text, path.string());
}

Status SaveCameraYaml(const Camera& camera, const std::filesystem::path& path) {
  try {
    cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) return IoError(path.string() + ": cannot write");
    fs << "image_width" << camera.width << "image_height" << camera.height;
    const cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
    fs << "camera_matrix" << k;
    std::vector<double> d = camera.distortion;
    if (d.empty()) d.assign(5, 0.0);
    fs << "distortion_coefficients" << cv::Mat(1, int(d.size()), CV_64F, d.data());
    if (!camera.name.empty()) fs << "camera_name" << camera.name;
    fs.release();
  } catch (const cv::Exception& e) {
    return IoError(path.string() + ": cannot write: " + e.what());
  }
  return Status::Ok();
}

namespace {

std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> SplitComma(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(Trim(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  out.push_back(Trim(cur));
  return out;
}

bool ParseDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *v = std::strtod(s.c_str(), &end);
  return errno == 0 && end == s.c_str() + s.size() && std::isfinite(*v);
}

}  // namespace

StatusOr<std::vector<OdometryRow>> ParseOdometryCsv(const std::string& text, const std::string& origin) {
  std::vector<OdometryRow> rows;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  std::set<int64_t> seen_index;
  std::set<std::string> seen_name;
  static const char* kColumns[5] = {"frame", "timestamp", "x", "y", "theta"};
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> cols = SplitComma(t);
    const std::string where = origin + ":" + std::to_string(line_no);
    if (!header_seen) {
      bool ok = cols.size() == 5;
      for (size_t i = 0; ok && i < 5; ++i) {
        std::string c = cols[i];
        for (char& ch : c) ch = char(std::tolower(static_cast<unsigned char>(ch)));
        ok = c == kColumns[i];
      }
      if (!ok) return InvalidArgument(where + ": expected the header 'frame,timestamp,x,y,theta'");
      header_seen = true;
      continue;
    }
    if (cols.size() != 5) {
      return InvalidArgument(where + ": expected 5 columns (frame,timestamp,x,y,theta), found " +
                             std::to_string(cols.size()));
    }
    OdometryRow row;
    row.line = line_no;
    if (cols[0].empty()) return InvalidArgument(where + ": empty frame column");
    const bool digits = cols[0].find_first_not_of("0123456789") == std::string::npos;
    if (digits) {
      if (cols[0].size() > 15) return InvalidArgument(where + ": frame index '" + cols[0] + "' is too large");
      row.index = std::stoll(cols[0]);
      if (!seen_index.insert(*row.index).second) {
        return InvalidArgument(where + ": frame " + cols[0] + " appears twice");
      }
    } else {
      row.name = cols[0];
      if (!seen_name.insert(row.name).second) {
        return InvalidArgument(where + ": frame '" + row.name + "' appears twice");
      }
    }
    if (!cols[1].empty()) {
      double ts = 0;
      if (!ParseDouble(cols[1], &ts)) return InvalidArgument(where + ": timestamp '" + cols[1] + "' is not a number");
      row.timestamp = ts;
    }
    double* dst[3] = {&row.pose.x, &row.pose.y, &row.pose.theta};
    for (int i = 0; i < 3; ++i) {
      if (!ParseDouble(cols[2 + i], dst[i])) {
        return InvalidArgument(where + ": " + kColumns[2 + i] + " '" + cols[2 + i] +
                               "' is not a finite number");
      }
    }
    rows.push_back(std::move(row));
  }
  if (!header_seen) return InvalidArgument(origin + ": empty odometry file (expected the header 'frame,timestamp,x,y,theta')");
  return rows;
}

StatusOr<std::vector<OdometryRow>> LoadOdometryCsv(const std::filesystem::path& path) {
  VMAP_ASSIGN_OR_RETURN(const std::string text, ReadFileBytes(path));
  return ParseOdometryCsv(text, path.string());
}

}  // namespace vmap
