"""The corpus vocabulary: a few hundred English words split into syllables, with stress and sound classes.

Words are written hyphenated by syllable, the stressed syllable marked with a leading ``'`` (content words);
function words carry no stress. Keywords of the three semantic gesture types (deictic, iconic, metaphoric) get
the matching keyword gesture in the motion and a labelled interval in the semantic TXT.

Each syllable gets a vowel class (its first vowel letter; unstressed syllables of multi-syllable words are
reduced to schwa) and an onset class (none / plosive / fricative / sonorant) from its leading consonant letters.
``VOWELS`` holds, per vowel class, the formants F1-F3 (Hz, adult male) and the mouth shape (jaw opening, lip
rounding, lip spreading in [0, 1]) used by the waveform and by the lip sync.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_FUNCTION = (
    "the a an and of to in is it for on with as at by from or but not be are was were we they he she his her my "
    "our your their will can do have has had so if then than what when who how all some more very just also only "
    "a-'bout in-to o-ver af-ter be-fore be-cause its them us him been would could should may might must such each "
    "an-y both few most oth-er same which while where why it's don't can't i'm"
).split()
_CONTENT = (
    "time year day way thing man world life work week case point home room fact school book word game job side "
    "kind head house friend group plan car food light voice face road team mind rule art town heart fun key start "
    "help talk turn show play move live think know want look make take come give find tell feel try leave call keep "
    "mean run hold bring write learn change watch stand lose pay meet great good new old sure clear full free strong "
    "hard true whole late bad low dark fast warm cold next young real best night plant sound test song street "
    "'peo-ple 'mo-ment 'sto-ry 'mon-ey 'ques-tion 'sys-tem 'pro-gram 'prob-lem 'num-ber 'wa-ter 'coun-try "
    "'stu-dent 'moth-er 'fa-ther 'mu-sic 'win-ter 'sum-mer 'morn-ing 'eve-ning 'din-ner 'pic-ture 'pa-per "
    "'gar-den 'win-dow 'teach-er 'doc-tor 'cof-fee 'mov-ie 'trav-el 'plan-et 'pro-ject 'broth-er 'sis-ter "
    "'per-son 'sea-son 'hap-py 'sim-ple 'fun-ny 'pret-ty 'nor-mal 'al-ways 'of-ten 'nev-er 'ma-ny 'some-thing "
    "'sto-ry-tell-er be-'gin for-'get be-'come de-'cide ex-'plain be-'lieve be-'tween a-'round a-'gain to-'day "
    "re-'port hel-'lo my-'self 'hun-dred 'dol-lar 'pre-sent 'fin-ish 'hap-pen 'fol-low 'an-swer 'of-fer 'lis-ten "
    "'fam-i-ly 'dif-fer-ent 'beau-ti-ful 'ev-ery-thing 'an-y-thing 'yes-ter-day 'se-ri-ous 'hol-i-day "
    "'cam-er-a 'in-ter-net 'cus-tom-er 'sud-den-ly 'an-i-mal 'vid-e-o 'ra-di-o 'choc-o-late 'res-tau-rant "
    "'en-er-gy 'mem-o-ry 'hos-pi-tal 'el-e-phant 'fa-vour-ite 'pos-si-ble 'cer-tain-ly 'tel-e-phone "
    "to-'mor-row re-'mem-ber to-'geth-er com-'pu-ter ba-'na-na pi-'an-o to-'ma-to de-'vel-op "
    "con-'sid-er ex-'am-ple ad-'ven-ture fan-'tas-tic mu-'se-um e-'nor-mous "
    "un-der-'stand en-ter-'tain in-tro-'duce o-ver-'come "
    "'ac-tu-al-ly 'ba-si-cal-ly 'def-i-nite-ly 'ab-so-lute-ly 'gen-er-al-ly 'per-son-al-ly 'in-ter-est-ing "
    "ex-'pe-ri-ence en-'vi-ron-ment tech-'nol-o-gy com-'mu-ni-ty e-'spe-cial-ly re-'la-tion-ship "
    "u-ni-'ver-si-ty op-por-'tu-ni-ty"
).split()
_KEYWORDS = {
    "deictic": "here there this that you me up down left right be-'hind 'for-ward a-'way 'in-side out-'side "
               "'near-by 'ev-ery-one",
    "iconic": "big small round tall long wide huge 'ti-ny 'cir-cle box ball 'moun-tain wave 'build-ing tree "
              "'bot-tle 'ta-ble bridge 'cor-ner 'bas-ket 'lad-der 'riv-er",
    "metaphoric": "i-'de-a love 'fu-ture im-'por-tant 'free-dom hope truth 'knowl-edge 'hap-pi-ness 'cul-ture "
                  "'val-ue dream 'pow-er 'bal-ance 'con-cept 'the-o-ry 'jus-tice 'spir-it 'mean-ing suc-'cess "
                  "'fail-ure 'prog-ress 'his-to-ry 'fam-ous 'peace",
}

SCHWA = 5
# vowel class: (F1, F2, F3) Hz, jaw opening, lip rounding, lip spreading
VOWELS = np.array([
    [750, 1200, 2600, 1.00, 0.0, 0.1],  # 0 "a" (father)
    [550, 1800, 2600, 0.70, 0.0, 0.5],  # 1 "e" (bed)
    [300, 2300, 3000, 0.35, 0.0, 0.9],  # 2 "i" (see)
    [500, 900, 2500, 0.70, 0.8, 0.0],  # 3 "o" (go)
    [320, 850, 2300, 0.35, 1.0, 0.0],  # 4 "u" (too)
    [500, 1500, 2500, 0.50, 0.2, 0.2],  # 5 schwa
])
FORMANTS, OPENING, ROUNDING, SPREADING = VOWELS[:, :3], VOWELS[:, 3], VOWELS[:, 4], VOWELS[:, 5]
NO_ONSET, PLOSIVE, FRICATIVE, SONORANT = 0, 1, 2, 3


@dataclass(frozen=True)
class LexWord:
    """A vocabulary word: ``syllables`` spelled, ``stress`` index (-1: unstressed function word), gesture type."""

    text: str
    syllables: tuple[str, ...]
    stress: int
    gesture: str  # "", "deictic", "iconic" or "metaphoric"

    @property
    def vowels(self) -> list[int]:
        reduce = len(self.syllables) > 1
        return [vowel_class(s) if i == self.stress or not reduce else SCHWA for i, s in enumerate(self.syllables)]

    @property
    def onsets(self) -> list[int]:
        return [onset_class(s) for s in self.syllables]


def vowel_class(syllable: str) -> int:
    """Vowel class of a spelled syllable: its first vowel letter (``y`` counts as "i"), schwa if none."""
    for letter in syllable:
        if letter in "aeiouy":
            return "aeiouy".index(letter) if letter != "y" else 2
    return SCHWA


def onset_class(syllable: str) -> int:
    """Onset class from the consonant letters before the syllable's first vowel."""
    onset = syllable[: next((i for i, c in enumerate(syllable) if c in "aeiouy"), len(syllable))]
    if not onset:
        return NO_ONSET
    if onset[:2] in ("th", "sh", "ch") or onset[0] in "sfzvhx":
        return FRICATIVE
    return PLOSIVE if onset[0] in "ptkbdgcq" else SONORANT


def _parse(spelled: str, gesture: str, function: bool) -> LexWord:
    parts = spelled.split("-")
    stress = -1 if function else next((i for i, p in enumerate(parts) if p.startswith("'")), 0)
    syllables = tuple(p.lstrip("'") for p in parts)
    return LexWord("".join(syllables), syllables, stress, gesture)


FUNCTION_WORDS = [_parse(w, "", True) for w in _FUNCTION]
CONTENT_WORDS = [_parse(w, "", False) for w in _CONTENT]
KEYWORDS = {kind: [_parse(w, kind, False) for w in words.split()] for kind, words in _KEYWORDS.items()}
VOCABULARY = FUNCTION_WORDS + CONTENT_WORDS + [w for words in KEYWORDS.values() for w in words]
