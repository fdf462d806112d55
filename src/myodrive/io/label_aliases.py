"""The built-in tables of :mod:`myodrive.io.labels`: aliases per canonical name, the
quantity each canonical name measures, the names matched only when asked for, and the
noise words dropped before comparing labels.

Aliases are written folded or not (they are normalised when a matcher is built): English
and Latin anatomical names (SENIAM's where it names the muscle), Spanish and Portuguese
names as the labs' export tools write them, and the common abbreviations. Muscles that are
easily confused with the ones myodrive uses (semimembranosus beside semitendinosus, the
short head of biceps femoris, vastus intermedius, ...) are in the table too, so that a
label naming them is never read as their neighbour.
"""

from __future__ import annotations

# Canonical name -> aliases (written in any case, with or without accents).
DEFAULT_ALIASES: dict[str, tuple[str, ...]] = {
    # thigh
    "RF": ("rectus femoris", "recto femoral", "recto femoris", "rectus femoralis", "rect fem"),
    "VM": ("vastus medialis", "vasto medial", "vasto medialis", "vastus medialis obliquus",
           "vasto medial oblicuo", "vmo"),
    "VL": ("vastus lateralis", "vasto lateral", "vasto lateralis", "vastus lat"),
    "VI": ("vastus intermedius", "vasto intermedio", "vasto intermedius"),
    "BF": ("biceps femoris", "biceps femoral", "bicep femoris", "biceps femoris long head",
           "biceps femoris caput longum", "bfl", "bflh", "bflong"),
    "BFS": ("biceps femoris short head", "biceps femoris caput breve", "bfsh", "bfs"),
    "ST": ("semitendinosus", "semitendinoso", "semitendinoso medial", "semiten"),
    "SM": ("semimembranosus", "semimembranoso", "semimem"),
    "AL": ("adductor longus", "aductor largo", "aductor longo", "add long"),
    "TFL": ("tensor fasciae latae", "tensor fascia lata", "tensor de la fascia lata"),
    "GMAX": ("gluteus maximus", "gluteo mayor", "gluteo maximo", "glut max", "gmax"),
    "GMED": ("gluteus medius", "gluteo medio", "glut med", "gmed"),
    # shank
    "TA": ("tibialis anterior", "tibial anterior", "tibialis anterior muscle", "tib ant",
           "tibant"),
    "TP": ("tibialis posterior", "tibial posterior", "tib post"),
    "PL": ("peroneus longus", "fibularis longus", "peroneo largo", "fibular longo", "per long"),
    "GL": ("gastrocnemius lateralis", "gastrocnemio lateral", "gastrocnemius lateral head",
           "gastrocnemius caput laterale", "lateral gastrocnemius", "gastrocnemio lateralis",
           "lg", "gal", "gas lat", "gastroc lat"),
    "GM": ("gastrocnemius medialis", "gastrocnemio medial", "gastrocnemius medial head",
           "medial gastrocnemius", "mg", "gam", "gas med", "gastroc med"),
    "SOL": ("soleus", "soleo"),
    # forearm and arm
    "FDS": ("flexor digitorum superficialis", "flexor superficial de los dedos"),
    "FDP": ("flexor digitorum profundus", "flexor profundo de los dedos"),
    "EDC": ("extensor digitorum communis", "extensor digitorum", "extensor comun de los dedos"),
    "FCR": ("flexor carpi radialis", "flexor radial del carpo"),
    "FCU": ("flexor carpi ulnaris", "flexor cubital del carpo"),
    "ECR": ("extensor carpi radialis", "extensor radial del carpo"),
    "ECU": ("extensor carpi ulnaris", "extensor cubital del carpo"),
    "BB": ("biceps brachii", "biceps braquial"),
    "TB": ("triceps brachii", "triceps braquial"),
    # angles and forces
    "FX": ("flexo extension", "flexoextension", "flexion extension", "knee flexion",
           "knee angle", "knee flexion angle", "angulo rodilla", "angulo de rodilla",
           "goniometer", "goniometro", "gonio"),
    "ANKLE": ("ankle", "ankle angle", "tobillo", "angulo tobillo", "tornozelo"),
    "HIP": ("hip", "hip angle", "cadera", "angulo cadera", "quadril"),
    "force": ("force", "fuerza", "forca", "load cell", "celula de carga", "dynamometer",
              "dinamometro", "dnm"),
    # the insect paper (matched only when a command asks for them)
    "levator": ("levator", "trochanteral levator", "levator trochanteris",
                "trochanter levator", "lev", "elevator"),
    "depressor": ("depressor", "trochanteral depressor", "depressor trochanteris",
                  "trochanter depressor", "slow depressor", "fast depressor", "dep"),
    "CTr": ("ctr", "ctr angle", "coxa trochanter", "coxa trochanter angle", "femur angle",
            "joint angle", "angle"),
}  # fmt: skip

# The quantity a canonical name measures (every other name is an EMG: a voltage). A label
# whose written unit measures something else never matches it ("Fx [N]" is no knee angle).
QUANTITY: dict[str, str] = {
    "FX": "angle", "ANKLE": "angle", "HIP": "angle", "CTr": "angle", "force": "force",
}  # fmt: skip

# Names matched only when a caller lists them (``among``): the insect paper's channels,
# whose short aliases ("dep", "angle") would otherwise claim other labs' labels.
SCOPED = frozenset({"levator", "depressor", "CTr"})

NOISE_WORDS = frozenset(
    {
        # signal kinds and instruments
        "emg", "semg", "raw", "signal", "senal", "sinal",
        # side markers
        "left", "right", "l", "r", "lt", "rt", "izq", "izquierdo", "izquierda", "der",
        "derecho", "derecha", "dx", "sx", "esq", "dir", "esquerdo", "direito",
        # anatomical fillers
        "m", "mm", "musculus", "muscle", "musculo",
    }
)  # fmt: skip
