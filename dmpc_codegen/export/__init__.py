"""Runs for Foxglove: MCAP recordings and the live WebSocket view.

``frames`` and ``scene`` turn rows into poses and Foxglove messages, ``channels`` publishes
them (well-known schemas for the 3-D scene, JSON for the numbers) on a foxglove Context,
``mcap_file`` writes a run to a file, ``live`` serves one as it happens, ``layout`` builds the
shipped layouts and ``plots`` draws the 3-D and deployment PNGs. The plans a run records are
in :mod:`dmpc_codegen.plans`.
"""
