# terraseg_model: U-Net modules, G/S hierarchy, checkpoints.
terraseg_library(NAME model DEPS terraseg_voxel ${TORCH_LIBRARIES})
