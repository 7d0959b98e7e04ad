"""Speech in and out: two recognisers behind one interface (pocketsphinx, embedded; vosk when a
model is found), the command grammar they decode against, the microphone (push-to-talk, or until
the words end) and espeak-ng.

    from dialog.speech import SpeechConfig, load_wav, make_recognizer
    print(make_recognizer(SpeechConfig(asr="auto")).transcribe(load_wav("cmd.wav")).text)
"""

from dialog.speech.audio import SAMPLE_RATE, has_speech, load_wav, save_wav, to_pcm16
from dialog.speech.capture import NOT_HEARD, Microphone
from dialog.speech.devices import InputDevice, find_input, list_inputs
from dialog.speech.errors import SpeechError
from dialog.speech.grammar import (
    COMBINED_FORMS,
    CONTROL,
    CORRECTIONS,
    NO,
    NO_FORMS,
    NOUNS,
    PICK_FORMS,
    PLACE_FORMS,
    YES,
    YES_FORMS,
    CommandGrammar,
    build_grammar,
)
from dialog.speech.microphone import PushToTalk
from dialog.speech.recognizer import (
    ENGINES,
    GRAMMARS,
    Recognizer,
    SpeechConfig,
    Transcript,
    make_recognizer,
)
from dialog.speech.tts import speak, synthesize
from dialog.speech.vosk_engine import VOSK_MODEL_DIRS, find_vosk_model

__all__ = [
    "COMBINED_FORMS",
    "CONTROL",
    "CORRECTIONS",
    "ENGINES",
    "GRAMMARS",
    "NO",
    "NO_FORMS",
    "NOT_HEARD",
    "NOUNS",
    "PICK_FORMS",
    "PLACE_FORMS",
    "SAMPLE_RATE",
    "VOSK_MODEL_DIRS",
    "YES",
    "YES_FORMS",
    "CommandGrammar",
    "InputDevice",
    "Microphone",
    "PushToTalk",
    "Recognizer",
    "SpeechConfig",
    "SpeechError",
    "Transcript",
    "build_grammar",
    "find_input",
    "find_vosk_model",
    "has_speech",
    "list_inputs",
    "load_wav",
    "make_recognizer",
    "save_wav",
    "speak",
    "synthesize",
    "to_pcm16",
]
