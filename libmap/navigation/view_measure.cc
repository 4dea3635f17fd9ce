#include "libmap/navigation/view_measure.h"

#include "libmap/navigation/lines_measurer.h"
#include "libmap/navigation/mi_measurer.h"

namespace vmap {

std::unique_ptr<ViewMeasurer> MakeViewMeasurer(const NavRoute& route, const NavigatorOptions& options) {
  if (route.family == KeyFamily::kMi) return MakeMiMeasurer(route, options);
  return MakeLinesMeasurer(route, options);
}

}  // namespace vmap
