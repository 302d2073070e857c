"""Online action recognition on top of learned (closed-loop) DMPs (seed 003 §3.3, §5.7).

* :class:`OnlineRecognizer` -- rolls every (action, object) pair out "in the mind" from the
  first observed state and decides, sample by sample, when one pair's path error is lowest
  by a margin and below a threshold;
* :class:`RecognitionResult` -- the decision, when it was made and with what confidence.
"""

from .online import OnlineRecognizer, RecognitionResult, path_distances

__all__ = ["OnlineRecognizer", "RecognitionResult", "path_distances"]
