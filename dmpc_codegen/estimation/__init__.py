"""Estimators that run inside an agent's turn on what its vehicle measured (never the world's
truth): the offset-free disturbance observer (``disturbance``)."""
