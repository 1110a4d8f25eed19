"""Files for other tools: the device-buffered USD recorder (one Xform per link, or UsdSkel) and clip
export (usd.py; usd_skel.py the UsdSkel layout, usd_prims.py the prims both layouts use). May import
assets/, sim/ and errors; never task/, learn/ or tools/."""
