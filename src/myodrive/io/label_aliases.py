"""The built-in tables of :mod:`myodrive.io.labels`: aliases per canonical name, and the
noise words dropped before comparing labels.

Aliases are written folded or not (they are normalised when a matcher is built): English
and Latin anatomical names (SENIAM's where it names the muscle), Spanish and Portuguese
names as the labs' export tools write them, and the common abbreviations.
"""

from __future__ import annotations

# Canonical name -> aliases (written in any case, with or without accents).
DEFAULT_ALIASES: dict[str, tuple[str, ...]] = {
    "RF": (
        "rectus femoris",
        "recto femoral",
        "recto femoris",
        "rectus femoralis",
        "rect fem",
        "rf",
    ),
    "BF": (
        "biceps femoris",
        "biceps femoral",
        "bicep femoris",
        "biceps femoris long head",
        "biceps femoris caput longum",
        "bfl",
        "bflh",
        "bf",
    ),
    "VM": (
        "vastus medialis",
        "vasto medial",
        "vasto medialis",
        "vastus medialis obliquus",
        "vasto medial oblicuo",
        "vmo",
        "vm",
    ),
    "VL": ("vastus lateralis", "vasto lateral", "vasto lateralis", "vl"),
    "ST": ("semitendinosus", "semitendinoso", "semitendineo", "semitendinoso medial", "st"),
    "TA": (
        "tibialis anterior",
        "tibial anterior",
        "tibialis anterior muscle",
        "tibial anterior",
        "tib ant",
        "ta",
    ),
    "GL": (
        "gastrocnemius lateralis",
        "gastrocnemio lateral",
        "gastrocnemius lateral head",
        "gastrocnemius caput laterale",
        "lateral gastrocnemius",
        "gastrocnemio lateralis",
        "gl",
        "lg",
        "gal",
        "gas lat",
    ),
    "GM": (
        "gastrocnemius medialis",
        "gastrocnemio medial",
        "gastrocnemius medial head",
        "medial gastrocnemius",
        "gm",
        "mg",
        "gam",
    ),
    "SOL": ("soleus", "soleo", "sol"),
    "FX": (
        "flexo extension",
        "flexoextension",
        "flexion extension",
        "knee flexion",
        "knee angle",
        "knee flexion angle",
        "angulo rodilla",
        "goniometer",
        "goniometro",
        "gonio",
        "fx",
    ),
    "force": (
        "force",
        "fuerza",
        "forca",
        "load cell",
        "celula de carga",
        "dynamometer",
        "dinamometro",
        "dnm",
    ),
    "levator": (
        "levator",
        "trochanteral levator",
        "levator trochanteris",
        "trochanter levator",
        "lev",
        "elevator",
    ),
    "depressor": (
        "depressor",
        "trochanteral depressor",
        "depressor trochanteris",
        "trochanter depressor",
        "slow depressor",
        "fast depressor",
        "dep",
        "ds",
        "df",
    ),
    "CTr": (
        "ctr",
        "ctr angle",
        "coxa trochanter",
        "coxa trochanter angle",
        "femur angle",
        "joint angle",
        "angle",
    ),
}

NOISE_WORDS = frozenset(
    {
        # signal kinds and instruments
        "emg",
        "semg",
        "raw",
        "signal",
        "senal",
        "sinal",
        # side markers
        "left",
        "right",
        "l",
        "r",
        "lt",
        "rt",
        "izq",
        "izquierdo",
        "izquierda",
        "der",
        "derecho",
        "derecha",
        "dx",
        "sx",
        "esq",
        "dir",
        "esquerdo",
        "direito",
        # anatomical fillers
        "m",
        "mm",
        "musculus",
        "muscle",
        "musculo",
    }
)
