"""Modal forms decomposed once per run: the names of :mod:`retrofit_control.linalg.modal_cache`, first defined here.

The content-keyed cache that lives only inside ``with modal_cache():`` moved down to
:mod:`retrofit_control.linalg.modal_cache`, so that the H∞ synthesis (which cannot import the analysis layer)
and :func:`~retrofit_control.linalg.modal.modal_form` itself use it: every eigendecomposition of a block,
in the syntheses, the norms, the cascade and the loops' verdicts, is looked up by the matrix's content.
:class:`~retrofit_control.linalg.modal_cache.ModalCache`, :func:`~retrofit_control.linalg.modal_cache.modal_cache`,
:func:`~retrofit_control.linalg.modal_cache.active_cache`, :func:`~retrofit_control.linalg.modal_cache.run_modal_form`
and :data:`~retrofit_control.linalg.modal_cache.MAX_BYTES` are still importable from here (the same objects).
"""

from __future__ import annotations

from retrofit_control.linalg.modal_cache import (  # noqa: F401 - moved there, re-exported
    MAX_BYTES,
    ModalCache,
    active_cache,
    modal_cache,
    run_modal_form,
)

__all__: list[str] = []
