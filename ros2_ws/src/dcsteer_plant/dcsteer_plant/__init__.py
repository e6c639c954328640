"""The simulated DC steer-by-wire truck (chapter 4 of Nhila 2018) and the CAN bridge."""
