// FaultModel: transducer faults injected by the simulator.
//
// A fault acts on one transducer's true cable travel (layout units) from a
// start time on, before the transducer and A/D errors of sensor_model.h (so an
// electrical reading of a faulty cable is still quantised and clamped to the
// A/D range). The kinds and the meaning of `size`:
//   stuck       the drum jams: the travel stays at its value at the first
//               sample at or after the start, plus `size`
//   jump        the travel reads `size` more (a slipped drum, a bad splice)
//   drift       the travel drifts by `size` per second after the start
//   snapped     the cable broke and the drum rewound: reads `size` (near 0;
//               size >= 0)
//   obstructed  the cable is deflected around an obstacle: reads `size` long
//               (size > 0)
//   dropout     no reading (an empty field in the readings CSV)
// IC 9254 (fault discussion after eq. 60) names the signs to look for:
// disagreeing three-transducer solutions, unrealistic rates of change,
// under-range and over-range.
//
// Text form (app flags): "type:transducer:start_s:size[:end_s]", e.g.
// "stuck:T2:10:0" or "jump:T1:30:0.5:60"; several joined by ','.
#ifndef WIREPOSE_SIMULATOR_FAULT_MODEL_H_
#define WIREPOSE_SIMULATOR_FAULT_MODEL_H_

#include <limits>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"

namespace wirepose {

enum class FaultKind { kStuck, kJump, kDrift, kSnapped, kObstructed, kDropout };
const char* FaultKindName(FaultKind kind);
bool ParseFaultKind(const std::string& name, FaultKind* kind);
// All kinds, in the order above.
const std::vector<FaultKind>& AllFaultKinds();

struct Fault {
  FaultKind kind = FaultKind::kJump;
  int transducer = -1;   // index into Layout::transducers
  double start_s = 0.0;  // active for start_s <= t < end_s
  double end_s = std::numeric_limits<double>::infinity();
  double size = 0.0;  // layout units (drift: layout units per second)

  bool ActiveAt(double t) const { return t >= start_s && t < end_s; }
};

// Parses one fault "type:transducer:start_s:size[:end_s]" against the layout
// (the transducer by id). Messages name the text and the bad field.
Status ParseFault(const std::string& text, const Layout& layout, Fault* fault);
// Parses a comma-separated list (empty text gives no faults).
Status ParseFaultList(const std::string& text, const Layout& layout, std::vector<Fault>* faults);
// Checks sizes and times (finite, start < end, snapped size >= 0, obstructed
// size > 0, transducer in range).
Status ValidateFault(const Fault& fault, const Layout& layout);
// "jump:T1:30:0.5" (end_s appended when finite).
std::string FaultToString(const Fault& fault, const Layout& layout);

// Applies a fault to a true travel at time t. `stuck_travel` is the travel
// latched at the fault's first active sample (used by kStuck). Returns NaN for
// a dropout.
double ApplyFault(const Fault& fault, double t, double true_travel, double stuck_travel);

}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_FAULT_MODEL_H_
