"""The paper's controllers: the proposed law and the NTSMC, NFTSMC, GNTSMC baselines (+ ``ctc``)."""

from __future__ import annotations

from .base import ControllerError, ControllerParams, StepInputError, StepOutputError
from .ctc import CTCParams
from .gntsmc import GNTSMCParams
from .nftsmc import NFTSMCParams
from .ntsmc import NTSMCParams
from .proposed import ProposedParams

#: name -> parameter class, in the paper's order (ctc last: it is ours, not the paper's)
REGISTRY: dict[str, type[ControllerParams]] = {
    "proposed": ProposedParams,
    "ntsmc": NTSMCParams,
    "nftsmc": NFTSMCParams,
    "gntsmc": GNTSMCParams,
    "ctc": CTCParams,
}
PAPER_CONTROLLERS = ("ntsmc", "nftsmc", "gntsmc", "proposed")


def resolve(controller: str | ControllerParams) -> ControllerParams:
    """A controller name (with the paper's defaults) or a parameter object -> parameter object."""
    if isinstance(controller, ControllerParams):
        return controller
    try:
        return REGISTRY[controller]()
    except KeyError:
        raise ControllerError(
            f"controller: got {controller!r}; expected one of {', '.join(REGISTRY)}"
        ) from None


__all__ = [
    "REGISTRY",
    "PAPER_CONTROLLERS",
    "ControllerError",
    "ControllerParams",
    "CTCParams",
    "GNTSMCParams",
    "NFTSMCParams",
    "NTSMCParams",
    "ProposedParams",
    "StepInputError",
    "StepOutputError",
    "resolve",
]
