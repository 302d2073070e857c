"""Online action recognition on top of learned (closed-loop) DMPs (seed 003 §3.3, §5.7).

* :class:`OnlineRecognizer` -- rolls every (action, object) pair out "in the mind" from the
  first observed state and decides, sample by sample, when one pair's path error is lowest
  by a margin and below a threshold;
  with ``predictive=H``, continuations of H samples are imagined from the *current* observed
  state at every sample and scored by a running Gaussian log-likelihood (posterior over pairs);
* :func:`causal_state_estimate`, :func:`continuation_distances`, :func:`first_state_distances` -- the
  pieces of that rule (``first_weight`` adds the first-state rollout, ``log_margin`` a two-best margin,
  ``shrinkage`` per-action noise scales shrunk towards the pooled one, :func:`shrink_variances`);
* :class:`RecognitionResult` -- the decision, when it was made and with what confidence.
"""

from lfdkit.recognition.online import (
    OnlineRecognizer,
    RecognitionResult,
    causal_state_estimate,
    continuation_distances,
    first_state_distances,
    path_distances,
    shrink_variances,
)

__all__ = ["OnlineRecognizer", "RecognitionResult", "path_distances", "causal_state_estimate", "continuation_distances",
           "first_state_distances", "shrink_variances"]
