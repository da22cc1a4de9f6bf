"""Experiments: compositions of the stages (the whole protocol, the robustness sweep)."""
