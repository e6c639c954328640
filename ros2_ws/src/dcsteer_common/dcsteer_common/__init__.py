"""Pieces every dcsteer package shares: parameter sets, QoS, diagnostics, main()."""
