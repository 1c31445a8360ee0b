#pragma once
// NumPy .npy files (format version 1.0), written from and read into Buffers.
// A single-field buffer becomes a plain array of shape (count,) or (count, components);
// a multi-field buffer becomes a structured dtype with one named field per layout field.
#include <string>

#include "core/buffer.h"

namespace hairref {

std::string npyHeader(const Buffer& b);  // the dictionary text, for tests and docs
void writeNpy(const std::string& path, const Buffer& b);
// Writes a plain float32 array of the given shape (images: H x W x C).
void writeNpyFloat(const std::string& path, const std::vector<float>& v, const std::vector<size_t>& shape);
// Reads a .npy written by writeNpy (or numpy) with a plain little-endian dtype
// (<f4, <f8, <u4, <i4, <f2, |u1) of 1 or 2 dimensions into a single-field buffer.
Buffer readNpy(const std::string& path);

}  // namespace hairref
