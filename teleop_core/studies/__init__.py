"""The studies: experiments over many runs of the loop, and the runner that spreads them.

Owns the runner (``runner``: serial, local processes, Ray) and its timing (``timing``), the
stability map and gain selection (``stability``, ``stability_plot``, ``sampled_bound``,
``kinds``), Z-width (``zwidth``), transparency (``transparency``), the delay study
(``delay``), the pair study (``pairs``), the soak (``soak``), the benchmark (``bench``,
``bench_checks``) and the comparison of replayed variants (``compare``). It imports
``loop`` and every layer under it; nothing imports it but the app.
"""
