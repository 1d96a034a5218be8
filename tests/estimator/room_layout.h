// A UWB-like test layout with bearing biases (layout.h): eight anchors at
// 1.04 m around a 7 x 6 m room and a trolley with three tags at 0.97 m (the
// shape of data/layouts/uwb_planar_rbl.json), every tag joined to every
// anchor, sigma 2 cm; each tag's bias of the size measured on the UWB run's
// calibration rows (docs/CALIBRATION.md, "Bearing bias").
#ifndef WIREPOSE_TESTS_ESTIMATOR_ROOM_LAYOUT_H_
#define WIREPOSE_TESTS_ESTIMATOR_ROOM_LAYOUT_H_

#include <string>

#include "estimator/layout.h"

namespace wirepose {
namespace testing_util {

inline Layout RoomLayout() {
  Layout l;
  l.name = "room";
  l.units = LengthUnit::kMeters;
  const double ax[8] = {-3.4, 0.0, 3.6, 3.6, 3.6, 0.0, -3.5, -3.5};
  const double ay[8] = {3.0, 3.0, 3.0, 0.0, -3.0, -3.0, -3.0, 0.0};
  for (int a = 0; a < 8; ++a)
    l.anchors.push_back({"a" + std::to_string(a), Eigen::Vector3d(ax[a], ay[a], 1.04)});
  const double bx[3] = {-0.07, -0.08, 0.2}, by[3] = {-0.14, 0.14, 0.15};
  const double c2[3] = {0.012, -0.013, 0.027}, s2[3] = {-0.032, 0.037, -0.018};
  for (int b = 0; b < 3; ++b) {
    Attachment m;
    m.id = "t" + std::to_string(b);
    m.xyz_machine = Eigen::Vector3d(bx[b], by[b], 0.97);
    m.bearing_bias = Eigen::Vector2d(c2[b], s2[b]);
    l.attachments.push_back(m);
  }
  for (int a = 0; a < 8; ++a)
    for (int b = 0; b < 3; ++b) {
      Transducer t;
      t.id = l.anchors[a].id + l.attachments[b].id;
      t.anchor = a;
      t.attachment = b;
      t.range = 15.0;
      t.sigma = 0.02;
      l.transducers.push_back(t);
    }
  return l;
}

inline Layout WithoutBias(Layout l) {
  for (Attachment& m : l.attachments) m.bearing_bias.setZero();
  return l;
}

}  // namespace testing_util
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_ESTIMATOR_ROOM_LAYOUT_H_
