"""Makes the app's font subsets from egui's fonts (viewer/fonts/README.md).

Usage: python3 subset.py DIR, DIR being the fonts/ folder of epaint_default_fonts-0.37.0 in
cargo's registry. Needs fontTools (pip install fonttools). Writes into this script's folder.
"""

import pathlib
import sys

from fontTools import subset
from fontTools.ttLib import TTFont

HERE = pathlib.Path(__file__).parent

UBUNTU = ("U+0020-007E,U+00A0-017F,U+0370-03FF,U+2000-206F,U+2070-209F,U+20AC,U+2190-21FF,"
          "U+2200-22FF,U+2300-23FF,U+25A0-25FF,U+2600-26FF,U+2713-2714,U+FFFD")
HACK = "U+0020-007E,U+00A0-00FF,U+0370-03FF,U+2010-205E,U+20AC,U+2190-21FF,U+2200-22FF,U+FFFD"


def cut(src, dst, unicodes, extra=()):
    # No hinting: the TrueType instructions are 40 % of these files, and egui's rasteriser
    # (skrifa) hints an instructionless font with its own autohinter instead.
    subset.main([str(src), f"--output-file={dst}", f"--unicodes={unicodes}",
                 "--layout-features=*", "--name-IDs=*", "--no-hinting", *extra])


def rename_as_derivative(path):
    """The Ubuntu Font Licence 1.0, 2(c): a modified version keeps the name and appends
    'derivative X'."""
    font = TTFont(path)
    for record in font["name"].names:
        if record.nameID in (1, 3, 4, 16, 18):
            record.string = record.toUnicode() + " derivative AAUBOT"
        elif record.nameID == 6:
            record.string = record.toUnicode() + "-derivative-AAUBOT"
    font.save(path)


def main(src):
    src = pathlib.Path(src)
    cut(src / "Ubuntu-Light.ttf", HERE / "Ubuntu-Light.ttf", UBUNTU,
        ["--drop-tables+=hdmx,VDMX"])
    rename_as_derivative(HERE / "Ubuntu-Light.ttf")
    cut(src / "Hack-Regular.ttf", HERE / "Hack-Regular.ttf", HACK)


if __name__ == "__main__":
    main(sys.argv[1])
