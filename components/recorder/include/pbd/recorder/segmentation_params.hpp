// The one declaration block of the segmentation parameters (pbd::recorder::SegmentationParams) shared by the
// components that turn a stream into demonstrations: `demo_recorder` (robot/state) and `vision_demo_capture`
// (a ball tracked in kinect/depth). Header-only, for components (it needs the runtime's pbd/component.hpp);
// the pbd::recorder core does not include it.
//
//   struct MyParams : pbd::recorder::SegmentationParams { ... };   // defaults changed in its constructor if need be
//   static void declare(pbd::Declare<My>& d) {
//     d.type(...).param(...);                                          // its own parameters
//     pbd::recorder::declare_segmentation_params(d, {{"manual", "motion"}, "hand", "tracked frames (the ball lost)"});
//     d.read(...).write(...);                                          // its ports
//   }
//   on_configure: recorder::recorder_config(params(), base) → RecorderConfig
#pragma once

#include <pbd/component.hpp>
#include <pbd/recorder/demo_recorder.hpp>

#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace pbd::recorder {

/// The words that differ between the sources in the parameters' descriptions and the segmentations offered.
struct SegmentationDocs {
  std::vector<std::string> segmentations{"manual", "teach_button", "motion"};   ///< choices of `segmentation`
  std::string subject = "arm";                   ///< what moves: "motion segmentation: speed below which the <subject> is still"
  std::string samples = "state samples";         ///< "largest time between two <samples> of a take"
};

namespace detail {
/// A SegmentationParams field as a field of the component's parameter struct P (derived from it).
template <class P, class F>
constexpr F P::*field_of(F SegmentationParams::*f) noexcept {
  return static_cast<F P::*>(f);
}
}  // namespace detail

/// Declares the segmentation parameters of SegmentationParams on `d` (C::Params derives from SegmentationParams);
/// their defaults are C::Params' (after its constructor).
template <class C>
pbd::Declare<C>& declare_segmentation_params(pbd::Declare<C>& d, const SegmentationDocs& docs = {}) {
  using P = pbd::detail::params_of_t<C>;
  static_assert(std::is_base_of_v<SegmentationParams, P>, "C::Params must derive from pbd::recorder::SegmentationParams");
  using detail::field_of;
  return d
      .param("dataset", field_of<P>(&SegmentationParams::dataset), "dataset of hands-free takes and of controls that name none")
      .param("dataset_dir", field_of<P>(&SegmentationParams::dataset_dir),
             "root folder of the datasets (<dir>/<dataset>/demo_NNNN.csv); empty: no files")
      .choice("segmentation", field_of<P>(&SegmentationParams::segmentation), docs.segmentations,
              "how takes start and stop besides recorder/control")
      .param("auto_save", field_of<P>(&SegmentationParams::auto_save), "publish and write each accepted take at once (false: wait for SAVE)")
      .param("min_samples", field_of<P>(&SegmentationParams::min_samples), "1", 3.0, 1e7, "fewest samples of a take")
      .param("min_duration_s", field_of<P>(&SegmentationParams::min_duration_s), "s", 0.0, 3600.0, "shortest take")
      .param("max_duration_s", field_of<P>(&SegmentationParams::max_duration_s), "s", 0.01, 3600.0, "longest take (bounds the buffers)")
      .param("max_gap_s", field_of<P>(&SegmentationParams::max_gap_s), "s", 1e-4, 10.0,
             "largest time between two " + docs.samples + " of a take")
      .param("onset_speed", field_of<P>(&SegmentationParams::onset_speed), "m/s", 1e-4, 2.0, "motion segmentation: speed that starts a take")
      .param("onset_time_s", field_of<P>(&SegmentationParams::onset_time_s), "s", 0.0, 10.0, "motion segmentation: for this long")
      .param("still_speed", field_of<P>(&SegmentationParams::still_speed), "m/s", 1e-5, 1.0,
             "motion segmentation: speed below which the " + docs.subject + " is still")
      .param("still_time_s", field_of<P>(&SegmentationParams::still_time_s), "s", 0.001, 10.0, "motion segmentation: for this long")
      .param("speed_filter_s", field_of<P>(&SegmentationParams::speed_filter_s), "s", 0.0, 2.0,
             "motion segmentation: time constant of the speed low-pass (sample noise)")
      .param("return_distance", field_of<P>(&SegmentationParams::return_distance), "m", 0.0, 10.0,
             "motion segmentation: a take ending farther from the dataset's mean end is a return move (0: off)");
}

}  // namespace pbd::recorder
