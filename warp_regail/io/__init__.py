"""Files for other tools: the device-buffered USD recorder and clip export. May import assets/,
sim/ and errors; never task/, learn/ or tools/."""
