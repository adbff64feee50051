# terraseg_train: dataset over HDF5 tiles, augmentation, trainer loop.
terraseg_library(NAME train DEPS terraseg_model terraseg_tiles terraseg_label PNG::PNG)
