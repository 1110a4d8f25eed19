"""Files for other tools: the device-buffered USD recorder (one Xform per link, or UsdSkel) and clip
export. May import assets/, sim/ and errors; never task/, learn/ or tools/."""
