//! Uniform blocks bound at dynamic offsets, one block per draw (a mirror path of the raster
//! frame, a face render of the ID pass): one layout entry, one upload and one binding rule for
//! both, so no block is written at hand-counted byte offsets.

use bytemuck::Pod;
use wgpu::util::DeviceExt;

/// The offset alignment every adapter accepts (`min_uniform_buffer_offset_alignment` ≤ 256).
pub const UNIFORM_ALIGNMENT: usize = 256;

/// Checked at compile time by the callers' `const _` assertions: a block is a whole number of
/// alignment units, so block `k` starts at `k · size_of::<T>()`.
pub const fn is_aligned_block<T>() -> bool {
    std::mem::size_of::<T>() % UNIFORM_ALIGNMENT == 0
}

/// A layout entry for blocks of `T` read at a dynamic offset.
pub fn dynamic_entry<T>(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<T>() as u64),
        },
        count: None,
    }
}

/// A layout entry for one uniform block read whole.
pub fn static_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// `blocks` uploaded back to back (each `size_of::<T>()`, a multiple of 256 bytes).
pub fn upload_blocks<T: Pod>(device: &wgpu::Device, label: &str, blocks: &[T]) -> wgpu::Buffer {
    assert!(is_aligned_block::<T>(), "uniform blocks must be whole multiples of {UNIFORM_ALIGNMENT} bytes");
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::cast_slice(blocks),
        usage: wgpu::BufferUsages::UNIFORM,
    })
}

/// The binding of one `T` block of `buffer` (the dynamic offset picks which).
pub fn block_binding<T>(buffer: &wgpu::Buffer) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: 0,
        size: wgpu::BufferSize::new(std::mem::size_of::<T>() as u64),
    })
}

/// The dynamic offset of block `k`.
pub fn block_offset<T>(k: usize) -> u32 {
    (k * std::mem::size_of::<T>()) as u32
}
