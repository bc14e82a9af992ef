"""Frame encoders (``vgg16``, ``simcnn``) and text encoders (``minilm``, ``openclip:…``, ``longclip:…``)."""

from model.encoders.frame import FrameEncoder, SimCNN, Vgg16Fc7, get_frame_encoder
from model.encoders.text import TextEncoder, get_text_encoder

__all__ = ["FrameEncoder", "SimCNN", "TextEncoder", "Vgg16Fc7", "get_frame_encoder", "get_text_encoder"]
