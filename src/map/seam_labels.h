// Private to the map layer: the per-pixel choice of a source image for the consensus backgrounds
// (consensus.h) as a labelling with seam costs, solved by α-expansion.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::consensus_internal {

// Data costs at or above this mark a label that is not available at the pixel.
constexpr float kUnusableCost = 1e7f;

// Labels l ∈ [0, images.size()) for the pixels of `region`, minimising
//   E = Σ_p cost_l(p)(p) + Σ_{p~q, 4-neighbours} [l_p ≠ l_q] (|I_lp(p) − I_lq(p)|∞ + |I_lp(q) − I_lq(q)|∞),
// the seam objective of "Interactive digital photomontage" (Agarwala et al., SIGGRAPH 2004; Kwatra et
// al. 2003): a seam is cheap only where the two sources agree on both sides. The pairwise term is a
// metric in the labels, so α-expansion (Boykov, Veksler & Zabih, PAMI 2001) applies, one max-flow
// per move and connected part of the region (the parts in parallel).
struct SeamLabelProblem {
  std::vector<cv::Mat> images; // CV_32FC3, one per label, all of one size
  std::vector<cv::Mat> costs;  // CV_32F, one per label: the data cost (≥ kUnusableCost: not available)
  cv::Mat region;              // CV_8U: the pixels to label; the others keep their label and are fixed
  int max_cycles = 2;          // sweeps over all labels (it stops earlier when a sweep changes nothing)
};

// *labels (CV_8U, the images' size): in, the initial labelling (usable labels in the region, fixed
// labels outside); out, the labelling after the expansion moves.
void SolveSeamLabels(const SeamLabelProblem& problem, cv::Mat* labels);

} // namespace ptzmr::consensus_internal
