// Loads a layout through the installed wirepose headers and library and prints
// the cable lengths at a pose: proof that find_package(wirepose) works.
#include <cstdio>

#include "estimator/cable_model.h"
#include "estimator/layout.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer LAYOUT.json\n");
    return 2;
  }
  wirepose::Layout layout;
  const wirepose::Status s = wirepose::LoadLayout(argv[1], &layout);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  Eigen::VectorXd d;
  wirepose::PredictDistances(layout, wirepose::Pose2(10, 0, 0), &d);
  for (int i = 0; i < d.size(); ++i)
    std::printf("%s %.6f\n", layout.transducers[i].id.c_str(), d[i]);
  return 0;
}
