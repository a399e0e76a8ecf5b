"""Tests of the discrete element module, runout.dem."""
