#include "libmap/matching/match.h"

#include <cstdio>
#include <random>

#include <opencv2/imgproc.hpp>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/core/types.h"
#include "libmap/features/lines.h"
#include "libmap/features/points.h"
#include "libmap/geometry/essential.h"
#include "libmap/geometry/trifocal.h"
#include "libmap/io/calibration.h"
#include "libmap/similarity/mutual_information.h"

namespace vmap {
namespace {

struct LoadedImage {
  std::string name;
  cv::Mat gray;
  cv::Mat color;  // BGR, for drawing
};

StatusOr<LoadedImage> Load(const std::filesystem::path& path) {
  auto bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  auto decoded = DecodeImage(*bytes);
  if (!decoded.ok()) return decoded.status().WithContext(path.string());
  cv::Mat px = decoded->pixels;
  if (px.depth() == CV_16U) px.convertTo(px, CV_8U, 1.0 / 257.0);
  LoadedImage out;
  out.name = path.string();
  if (px.channels() == 1) {
    out.gray = px;
    cv::cvtColor(px, out.color, cv::COLOR_GRAY2BGR);
  } else {
    out.color = px.channels() == 4 ? cv::Mat() : px;
    if (px.channels() == 4) cv::cvtColor(px, out.color, cv::COLOR_BGRA2BGR);
    cv::cvtColor(out.color, out.gray, cv::COLOR_BGR2GRAY);
  }
  return out;
}

Status SameSize(const LoadedImage& a, const LoadedImage& b, const char* why) {
  if (a.gray.size() == b.gray.size()) return Status::Ok();
  return InvalidArgument(std::string(why) + " needs images of the same size: " + a.name + " is " +
                         std::to_string(a.gray.cols) + "x" + std::to_string(a.gray.rows) + ", " + b.name + " is " +
                         std::to_string(b.gray.cols) + "x" + std::to_string(b.gray.rows));
}

cv::Scalar Color(int k) {
  std::mt19937 rng(static_cast<uint32_t>(k) * 2654435761u);
  return cv::Scalar(64 + rng() % 192, 64 + rng() % 192, 64 + rng() % 192);
}

cv::Point2f P(const Eigen::Vector2d& p, const cv::Point2f& offset) {
  return cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())) + offset;
}

}  // namespace

const char* MatchFeaturesName(MatchFeatures f) {
  switch (f) {
    case MatchFeatures::kMi: return "mi";
    case MatchFeatures::kLines: return "lines";
    case MatchFeatures::kPoints: return "points";
    case MatchFeatures::kLinesPoints: return "lines+points";
  }
  return "?";
}

StatusOr<MatchFeatures> ParseMatchFeatures(std::string_view name) {
  for (auto f : {MatchFeatures::kMi, MatchFeatures::kLines, MatchFeatures::kPoints, MatchFeatures::kLinesPoints}) {
    if (name == MatchFeaturesName(f)) return f;
  }
  return InvalidArgument("unknown feature family '" + std::string(name) + "' (mi, lines, points, lines+points)");
}

Status MatchOptions::Validate() const {
  if (images.size() < 2 || images.size() > 3) {
    return InvalidArgument("match needs 2 or 3 images, got " + std::to_string(images.size()));
  }
  return Status::Ok();
}

StatusOr<MatchReport> RunMatch(const MatchOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  std::vector<LoadedImage> img;
  for (const auto& p : options.images) {
    VMAP_ASSIGN_OR_RETURN(LoadedImage li, Load(p));
    img.push_back(std::move(li));
  }
  MatchReport report;
  report.features = options.features;
  const bool want_lines = options.features == MatchFeatures::kLines || options.features == MatchFeatures::kLinesPoints;
  const bool want_points = options.features == MatchFeatures::kPoints || options.features == MatchFeatures::kLinesPoints;

  Camera camera;
  if (options.camera_file) {
    VMAP_ASSIGN_OR_RETURN(camera, LoadCameraYaml(*options.camera_file));
    if (camera.width > 0 && (camera.width != img[0].gray.cols || camera.height != img[0].gray.rows)) {
      return InvalidArgument(options.camera_file->string() + " is calibrated for " + std::to_string(camera.width) + "x" +
                             std::to_string(camera.height) + " but " + img[0].name + " is " +
                             std::to_string(img[0].gray.cols) + "x" + std::to_string(img[0].gray.rows));
    }
  } else {
    camera.width = img[0].gray.cols;
    camera.height = img[0].gray.rows;
    camera.fx = camera.fy = img[0].gray.cols;
    camera.cx = 0.5 * (camera.width - 1);
    camera.cy = 0.5 * (camera.height - 1);
    report.camera_assumed = true;
  }

  // Drawing canvas: the images side by side.
  const bool draw = options.draw_file.has_value();
  cv::Mat canvas;
  std::vector<cv::Point2f> offset;
  if (draw) {
    int width = 0, height = 0;
    for (const auto& i : img) {
      offset.emplace_back(static_cast<float>(width), 0.f);
      width += i.color.cols;
      height = std::max(height, i.color.rows);
    }
    canvas = cv::Mat(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
    for (size_t k = 0; k < img.size(); ++k) {
      img[k].color.copyTo(canvas(cv::Rect(static_cast<int>(offset[k].x), 0, img[k].color.cols, img[k].color.rows)));
    }
  }

  if (options.features == MatchFeatures::kMi) {
    VMAP_RETURN_IF_ERROR(SameSize(img[0], img[1], "mutual information"));
    auto r = RegisterMi(img[1].gray, img[0].gray);
    if (!r.ok()) return r.status().WithContext(img[0].name + " vs " + img[1].name);
    report.mi = MiReport{r->mi, r->shift};
    if (draw) {
      const cv::Point2f c(img[0].gray.cols / 2.f, img[0].gray.rows / 2.f);
      const cv::Point2f s(static_cast<float>(r->shift.x()), static_cast<float>(r->shift.y()));
      cv::circle(canvas, c, 6, cv::Scalar(0, 255, 0), 2);
      cv::arrowedLine(canvas, c + offset[1], c + s + offset[1], cv::Scalar(0, 255, 0), 2);
    }
  }

  if (want_lines) {
    LineDetector detector;
    std::vector<DetectedLines> lines;
    LineReport lr;
    for (const auto& i : img) {
      auto l = detector.Detect(i.gray);
      if (!l.ok()) return l.status().WithContext(i.name);
      lr.detected.push_back(l->size());
      lines.push_back(std::move(*l));
    }
    const std::vector<LineMatch> m01 = MatchLines(lines[0], lines[1]);
    lr.matched = static_cast<int>(m01.size());
    lr.inliers = lr.matched;
    std::vector<LineTripletMatch> triplets;
    std::vector<bool> inlier;
    if (img.size() == 3) {
      triplets = MatchThreeViews(lines[0], lines[1], lines[2], {}, &m01);
      lr.three_view = static_cast<int>(triplets.size());
      std::vector<LineTriplet> segs;
      for (const auto& t : triplets) {
        segs.push_back({{lines[0].segments[t.i0], lines[1].segments[t.i1], lines[2].segments[t.i2]}});
      }
      inlier.assign(triplets.size(), false);
      lr.inliers = 0;
      auto r = EstimateTrifocalRansac(segs);
      if (r.ok()) {
        lr.inliers = static_cast<int>(r->inliers.size());
        for (int k : r->inliers) inlier[k] = true;
      }
    }
    if (draw) {
      if (img.size() == 3) {
        for (size_t k = 0; k < triplets.size(); ++k) {
          const int idx[3] = {triplets[k].i0, triplets[k].i1, triplets[k].i2};
          const cv::Scalar c = inlier[k] ? Color(static_cast<int>(k)) : cv::Scalar(0, 0, 255);
          for (int v = 0; v < 3; ++v) {
            const auto& s = lines[v].segments[idx[v]];
            cv::line(canvas, P(s.start, offset[v]), P(s.end, offset[v]), c, 2);
          }
        }
      } else {
        for (size_t k = 0; k < m01.size(); ++k) {
          const cv::Scalar c = Color(static_cast<int>(k));
          const auto& sa = lines[0].segments[m01[k].a];
          const auto& sb = lines[1].segments[m01[k].b];
          cv::line(canvas, P(sa.start, offset[0]), P(sa.end, offset[0]), c, 2);
          cv::line(canvas, P(sb.start, offset[1]), P(sb.end, offset[1]), c, 2);
          cv::line(canvas, P(sa.Midpoint(), offset[0]), P(sb.Midpoint(), offset[1]), c, 1);
        }
      }
    }
    report.lines = lr;
  }

  if (want_points) {
    PointReport pr;
    std::vector<cv::Point2f> xa, xb;
    if (options.points_mode == PointsMode::kMatch) {
      const DescribedPoints pa = DetectOrb(img[0].gray), pb = DetectOrb(img[1].gray);
      pr.detected = {pa.size(), pb.size()};
      for (const auto& m : MatchDescribedPoints(pa, pb)) {
        xa.push_back(pa.points[m.a]);
        xb.push_back(pb.points[m.b]);
      }
    } else {
      VMAP_RETURN_IF_ERROR(SameSize(img[0], img[1], "KLT tracking"));
      const auto corners = DetectCorners(img[0].gray);
      pr.detected = {static_cast<int>(corners.size()), static_cast<int>(DetectCorners(img[1].gray).size())};
      for (const auto& t : TrackCorners(img[0].gray, img[1].gray, corners)) {
        xa.push_back(corners[t.index]);
        xb.push_back(t.position);
      }
    }
    pr.matched = static_cast<int>(xa.size());
    std::vector<uint8_t> mask(xa.size(), 0);
    if (xa.size() >= 5) {
      auto e = EstimateEssentialRansac(xa, xb, camera);
      if (e.ok()) {
        pr.inliers = e->num_inliers;
        mask = e->inlier_mask;
      }
    }
    if (draw) {
      for (size_t k = 0; k < xa.size(); ++k) {
        const cv::Scalar c = mask[k] ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 0, 255);
        cv::circle(canvas, xa[k] + offset[0], 3, c, 1);
        cv::circle(canvas, xb[k] + offset[1], 3, c, 1);
        if (mask[k]) cv::line(canvas, xa[k] + offset[0], xb[k] + offset[1], c, 1);
      }
    }
    report.points = pr;
  }

  if (draw) {
    VMAP_ASSIGN_OR_RETURN(std::string png, EncodePng(canvas));
    VMAP_RETURN_IF_ERROR(WriteFileAtomic(*options.draw_file, png));
  }
  return report;
}

nlohmann::json ToJson(const MatchReport& r) {
  nlohmann::json j;
  j["features"] = MatchFeaturesName(r.features);
  if (r.lines) {
    nlohmann::json l{{"detected", r.lines->detected}, {"matched", r.lines->matched}};
    if (r.lines->three_view) l["three_view"] = *r.lines->three_view;
    l["inliers"] = r.lines->inliers;
    j["lines"] = l;
  }
  if (r.points) {
    j["points"] = {{"detected", r.points->detected}, {"matched", r.points->matched}, {"inliers", r.points->inliers}};
  }
  if (r.mi) j["mi"] = {{"value", r.mi->value}, {"shift", {r.mi->shift.x(), r.mi->shift.y()}}};
  return j;
}

std::string ToText(const MatchReport& r) {
  std::string out;
  char buf[256];
  auto list = [](const std::vector<int>& v) {
    std::string s;
    for (size_t i = 0; i < v.size(); ++i) s += (i ? " / " : "") + std::to_string(v[i]);
    return s;
  };
  if (r.lines) {
    std::snprintf(buf, sizeof(buf), "lines:  detected %s, matched %d", list(r.lines->detected).c_str(), r.lines->matched);
    out += buf;
    if (r.lines->three_view) {
      std::snprintf(buf, sizeof(buf), ", three-view %d, trifocal inliers %d", *r.lines->three_view, r.lines->inliers);
      out += buf;
    }
    out += "\n";
  }
  if (r.points) {
    std::snprintf(buf, sizeof(buf), "points: detected %s, matched %d, 5-point inliers %d%s\n",
                  list(r.points->detected).c_str(), r.points->matched, r.points->inliers,
                  r.camera_assumed ? " (no --camera: f = image width assumed)" : "");
    out += buf;
  }
  if (r.mi) {
    std::snprintf(buf, sizeof(buf), "mi:     %.4f at shift (%.2f, %.2f) px\n", r.mi->value, r.mi->shift.x(), r.mi->shift.y());
    out += buf;
  }
  return out;
}

}  // namespace vmap
