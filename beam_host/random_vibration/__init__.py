"""Random vibration: a PSD of the excitation (:mod:`~beam_host.random_vibration.psd`)
and the structure's RMS response to it, empty and loaded, by co-simulated
realisations or statistical linearisation (:mod:`~beam_host.random_vibration.response`)."""
