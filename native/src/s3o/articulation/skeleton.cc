#include "s3o/articulation/skeleton.h"

#include <cmath>
#include <set>

#include "s3o/core/error.h"

namespace s3o {

void Skeleton::Check() const {
  if (bones.empty()) throw Error("the skeleton has no bones");
  std::set<std::string> names;
  for (int i = 0; i < size(); ++i) {
    const Bone& b = bones[i];
    if (i == 0 && b.parent != -1) throw Error("the first bone of the skeleton must be its root");
    if (i > 0 && (b.parent < 0 || b.parent >= i))
      throw Error("bone " + std::to_string(i) + " (" + b.name +
                  ") must have a parent that comes before it");
    if (!names.insert(b.name).second) throw Error("bone name '" + b.name + "' is used twice");
    if (!b.head.allFinite() || !b.tail.allFinite() || !std::isfinite(b.radius))
      throw Error("bone '" + b.name + "' has non-finite coordinates");
  }
}

}  // namespace s3o
