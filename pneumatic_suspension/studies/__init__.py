"""The offline studies: the paper's test (``simulation``), the steady pipe
(``steady``), the frequency sweep and its fit (``sweep``, ``fit``), a bag
replayed through a model (``replay``)."""
