//! URDF import (to be written).
