"""The speech timeline of one file: phrases, words, syllables, prosody and the gestures they trigger.

``make_timeline(rng, duration, speaker, emotion, conversation)`` -> ``Timeline``:

- Phrases of 3-10 words separated by pauses (log-normal around 0.45 s, scaled by the speaker, divided by the
  emotion's rate; conversation takes add listening pauses of 1.5-3 s). Leading and trailing silence.
- Words: 45 % function words, at most one semantic keyword per phrase (probability 0.35), the rest content words.
- Syllables: duration 1 / rate, log-normal jitter, stressed x1.35, function words x0.8, phrase-final x1.3; an
  onset consonant (plosive / fricative / sonorant) takes the first 20-35 % of the syllable, the vowel the rest.
- Prosody per syllable: loudness (stressed 1.0, unstressed 0.55, phrase declination) and pitch accent strength
  (keywords always, other stressed content syllables with probability 0.55, the phrase's last content word 0.8).
- Gesture events: every keyword gives a keyword gesture over the word (from 0.35 s before to 0.25 s after) with a
  random level l/m/h; accented syllables outside keyword gestures get a beat stroke (probability = the speaker's
  ``beat_probability`` times the emotion's motion energy, at least 0.6 s apart) whose hand speed peaks at the
  syllable onset. Strong accents (>= 0.7) are "emphasis" events: brow raise in the face, nod and lean in the body.
  Which hands and which shape a gesture takes is the motion's choice (``motion``), not the timeline's.
- Drives of the motion derived from the speech alone: ``Timeline.beat_phase`` (one cycle per stressed syllable),
  ``Timeline.phrase_phase`` (one cycle per phrase), ``Timeline.loudness`` (smoothed syllable loudness),
  ``Timeline.speaking`` (speech activity) and ``Timeline.emphasis_curve`` (shared with the face).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lexicon import CONTENT_WORDS, FRICATIVE, FUNCTION_WORDS, KEYWORDS, NO_ONSET, PLOSIVE, SONORANT, LexWord
from .styles import EmotionStyle, SpeakerStyle

# Semantic TXT type codes (docs/FORMATS.md 4.4) and the score hipkit writes for each (assumed; BEAT's example
# line pairs 08_metaphoric_l with 0.8).
SEMANTIC_SCORES = {"01_beat": 0.2, "02_deictic_l": 0.4, "03_deictic_m": 0.5, "04_deictic_h": 0.6,
                   "05_iconic_l": 0.6, "06_iconic_m": 0.7, "07_iconic_h": 0.8, "08_metaphoric_l": 0.8,
                   "09_metaphoric_m": 0.9, "10_metaphoric_h": 1.0}
_FIRST_CODE = {"deictic": 2, "iconic": 5, "metaphoric": 8}
_ONSET_FRACTION = {NO_ONSET: 0.0, PLOSIVE: 0.28, FRICATIVE: 0.35, SONORANT: 0.2}
EMPHASIS_ACCENT = 0.7


@dataclass(frozen=True)
class GestureEvent:
    """A gesture: ``kind`` "beat" / "deictic" / "iconic" / "metaphoric", ``level`` 0..2, times in seconds."""

    kind: str
    level: int
    start: float
    end: float
    peak: float  # beat: stroke time (peak hand speed); keyword: the stressed syllable onset
    strength: float  # 0..1
    keyword: str

    @property
    def code(self) -> str:
        if self.kind == "beat":
            return "01_beat"
        number = _FIRST_CODE[self.kind] + self.level
        return f"{number:02d}_{self.kind}_{'lmh'[self.level]}"


@dataclass
class Timeline:
    """All timing of one file. Syllable arrays are (S,); ``words`` are (text, start, end) with "" for pauses."""

    duration: float
    words: list[tuple[str, float, float]]
    phrases: np.ndarray  # (P, 2) start, end
    syl_start: np.ndarray
    syl_nucleus: np.ndarray  # vowel onset
    syl_end: np.ndarray
    syl_vowel: np.ndarray  # int vowel class
    syl_onset: np.ndarray  # int onset class
    syl_stressed: np.ndarray  # bool
    syl_gain: np.ndarray  # loudness 0..1
    syl_accent: np.ndarray  # pitch accent strength 0..1
    gestures: list[GestureEvent]

    @property
    def emphasis(self) -> tuple[np.ndarray, np.ndarray]:
        """(E,) times and (E,) strengths of strong pitch accents (syllable onsets)."""
        strong = self.syl_accent >= EMPHASIS_ACCENT
        return self.syl_start[strong], self.syl_accent[strong]

    def emphasis_curve(self, times: np.ndarray, delay: float = 0.12, width: float = 0.09) -> np.ndarray:
        """(T,) sum of Gaussian pulses (``strength`` high, ``delay`` s after each emphasis onset): drives the brow
        raises of the face and the nods / leans of the body alike."""
        onsets, strengths = self.emphasis
        curve = np.zeros(len(times))
        for onset, strength in zip(onsets, strengths):
            near = np.abs(times - onset - delay) < 5 * width
            curve[near] += strength * np.exp(-0.5 * ((times[near] - onset - delay) / width) ** 2)
        return curve

    def speaking(self, times: np.ndarray, lead: float = 0.15, ramp: float = 0.5) -> np.ndarray:
        """(T,) speech activity in [0, 1] at ``times``: 1 from ``lead`` s before a phrase to ``lead`` s after it,
        raised-cosine ramps of ``ramp`` s outside that (hands reach gesture space before the first word)."""
        inside = np.zeros(len(times))
        for start, end in self.phrases:
            ramps = np.minimum((times - (start - lead - ramp)) / ramp, ((end + lead + ramp) - times) / ramp)
            inside = np.maximum(inside, np.clip(ramps, 0.0, 1.0))
        return 0.5 - 0.5 * np.cos(np.pi * inside)

    def beat_phase(self, times: np.ndarray) -> np.ndarray:
        """(T,) rhythm phase in cycles: k at the onset of the k-th stressed syllable, linear in between (so its
        rate is the local rate of stressed syllables), held before the first and after the last."""
        anchors = self.syl_start[self.syl_stressed]
        if len(anchors) == 0:
            return np.zeros(len(times))
        return np.interp(times, anchors, np.arange(len(anchors), dtype=np.float64))

    def phrase_phase(self, times: np.ndarray) -> np.ndarray:
        """(T,) phrase phase in cycles: from p to p + 1 over the p-th phrase, held in the pauses."""
        if len(self.phrases) == 0:
            return np.zeros(len(times))
        return np.interp(times, self.phrases.reshape(-1), np.repeat(np.arange(len(self.phrases) + 1.0), 2)[1:-1])

    def loudness(self, times: np.ndarray, smoothing: float = 0.12) -> np.ndarray:
        """(T,) syllable loudness (``syl_gain`` over each syllable, 0 in pauses) smoothed by a Gaussian of
        ``smoothing`` s."""
        loud = np.zeros(len(times))
        for start, end, gain in zip(self.syl_start, self.syl_end, self.syl_gain):
            loud[(times >= start) & (times < end)] = gain
        step = times[1] - times[0] if len(times) > 1 else 1.0
        offsets = np.arange(-3 * smoothing, 3 * smoothing + step / 2, step)
        kernel = np.exp(-0.5 * (offsets / smoothing) ** 2)
        return np.convolve(loud, kernel / kernel.sum(), mode="same")


def _choose_word(rng: np.random.Generator, keyword: bool) -> LexWord:
    if keyword:
        kind = ["deictic", "iconic", "metaphoric"][rng.integers(3)]
        return KEYWORDS[kind][rng.integers(len(KEYWORDS[kind]))]
    pool = FUNCTION_WORDS if rng.random() < 0.45 else CONTENT_WORDS
    return pool[rng.integers(len(pool))]


def make_timeline(rng: np.random.Generator, duration: float, speaker: SpeakerStyle, emotion: EmotionStyle,
                  conversation: bool) -> Timeline:
    """Sample the timeline of a ``duration``-second file (see the module docstring for the process)."""
    rate = speaker.syllable_rate * emotion.rate
    words: list[tuple[str, float, float]] = []
    syllables: list[tuple] = []  # start, nucleus, end, vowel, onset, stressed, gain, accent
    keyword_words: list[tuple[LexWord, float, float, float]] = []  # word, start, end, stressed onset
    phrases = []
    t = rng.uniform(0.3, 0.6)
    words.append(("", 0.0, t))
    while t < duration - 1.0:
        phrase_start, n_words = t, int(rng.integers(3, 11))
        keyword_at = int(rng.integers(n_words)) if rng.random() < 0.35 else -1
        phrase_syllables = []
        for position in range(n_words):
            word = _choose_word(rng, position == keyword_at)
            if t + 2.5 * len(word.syllables) / rate > duration - 0.25:  # keep the phrase inside the file
                if position:
                    break
                word = FUNCTION_WORDS[0]
            word_start, stressed_onset = t, t
            for i, (vowel, onset) in enumerate(zip(word.vowels, word.onsets)):
                stressed = i == word.stress
                weight = 1.35 if stressed else 0.8 if word.stress < 0 else 1.0
                length = np.clip(rng.lognormal(0.0, 0.15), 0.7, 1.4) * weight / rate
                nucleus = t + length * _ONSET_FRACTION[onset]
                accent = 0.0
                if stressed and (word.gesture or rng.random() < 0.55):
                    accent = rng.uniform(0.7, 1.0) if word.gesture else rng.uniform(0.4, 1.0)
                gain = (1.0 if stressed else 0.55) * rng.lognormal(0.0, 0.1)
                phrase_syllables.append([t, nucleus, t + length, vowel, onset, stressed, gain, accent])
                stressed_onset = t if stressed else stressed_onset
                t += length
            words.append((word.text, word_start, t))
            if word.gesture:
                keyword_words.append((word, word_start, t, stressed_onset))
        phrase_syllables[-1][2] += 0.3 * (phrase_syllables[-1][2] - phrase_syllables[-1][1])  # final lengthening
        t = phrase_syllables[-1][2]
        words[-1] = (words[-1][0], words[-1][1], t)
        last_stressed = [s for s in phrase_syllables if s[5]]
        if last_stressed and last_stressed[-1][7] == 0 and rng.random() < 0.8:
            last_stressed[-1][7] = rng.uniform(0.6, 1.0)
        for k, syllable in enumerate(phrase_syllables):  # declination of loudness over the phrase
            syllable[6] *= 1.0 - 0.25 * k / max(1, len(phrase_syllables) - 1)
        syllables.extend(phrase_syllables)
        phrases.append((phrase_start, t))
        pause = rng.lognormal(np.log(0.45), 0.35) * speaker.pause_scale / emotion.rate
        if conversation and rng.random() < 0.3:
            pause += rng.uniform(1.5, 3.0)
        pause_end = min(duration, t + pause)
        words.append(("", t, pause_end))
        t = pause_end
    if t < duration:
        words[-1] = ("", words[-1][1], duration)  # the last interval is always a pause: stretch it to the end
    words = [(text, float(start), float(end)) for text, start, end in words]
    columns = np.array(syllables, dtype=np.float64).reshape(-1, 8).T
    timeline = Timeline(duration, words, np.array(phrases).reshape(-1, 2), columns[0], columns[1], columns[2],
                        columns[3].astype(int), columns[4].astype(int), columns[5].astype(bool),
                        np.clip(columns[6], 0, 1), columns[7], [])
    timeline.gestures = _gesture_events(rng, timeline, keyword_words, speaker, emotion)
    return timeline


def _gesture_events(rng: np.random.Generator, timeline: Timeline, keyword_words: list, speaker: SpeakerStyle,
                    emotion: EmotionStyle) -> list[GestureEvent]:
    """Keyword gestures over keywords and beat strokes on the remaining pitch accents (sorted by start)."""
    events = []
    for word, start, end, onset in keyword_words:
        level = int(rng.choice(3, p=[0.5, 0.3, 0.2]))
        events.append(GestureEvent(word.gesture, level, max(0.0, start - 0.35), min(timeline.duration, end + 0.25),
                                   onset, 0.6 + 0.2 * level, word.text))
    busy = [(e.start - 0.2, e.end + 0.2) for e in events]
    probability = min(1.0, speaker.beat_probability * emotion.motion_energy)
    last_stroke = -1.0
    for onset, accent in zip(timeline.syl_start, timeline.syl_accent):
        if accent <= 0 or onset - last_stroke < 0.6 or any(a <= onset <= b for a, b in busy):
            continue
        if rng.random() >= probability:
            continue
        keyword = next(text for text, s, e in timeline.words if s <= onset < e)
        events.append(GestureEvent("beat", 0, max(0.0, onset - 0.2), min(timeline.duration, onset + 0.15),
                                   float(onset), float(accent), keyword))
        last_stroke = onset
    return sorted(events, key=lambda e: e.start)
