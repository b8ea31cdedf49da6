// The translation unit that builds the libtorch precompiled header (cmake/TorchPch.cmake).
