"""Lab Streaming Layer bridges: an amplifier's LSL stream in as ``bci/eeg``, and the bus's EEG and
events out as LSL streams (``surrogate eeg --source lsl``, ``surrogate lsl-out``)."""
