/* Preloaded by scripts/sanitize: dlclose does nothing, so the Vulkan driver and layers stay
   mapped after vkDestroyInstance and LeakSanitizer can name them (tests/sanitize/lsan.supp). */
int dlclose(void* handle) {
  (void)handle;
  return 0;
}
