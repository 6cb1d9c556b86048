"""quadlink firmware emulator: a twin of the APM 2.6 firmware and the vehicles' physics."""
