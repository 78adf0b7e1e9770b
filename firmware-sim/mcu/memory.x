/* Memory of the deployment target, a Cortex-M4F with 512 KiB flash and 64 KiB RAM, placed on
 * QEMU's mps2-an386 machine (the AN385 memory map with a Cortex-M4): code memory is ZBT SSRAM1
 * at 0x0000_0000 (4 MiB on the board; the CPU boots from its vector table there) and data memory
 * is ZBT SSRAM2/3 at 0x2000_0000 (4 MiB). Only a deployment-sized window of each is declared, so
 * the link fails ("will not fit in region") when the program outgrows the real device.
 *
 * lbssd_firmware_sim::limits holds the same numbers (a test checks that they agree). */
FLASH_ORIGIN = 0x00000000;
FLASH_SIZE   = 512K;
RAM_ORIGIN   = 0x20000000;
RAM_SIZE     = 64K;
/* The least stack left after .data and .bss; the encoder needs about 2.3 KiB. */
MIN_STACK    = 16K;

MEMORY
{
  FLASH : ORIGIN = FLASH_ORIGIN, LENGTH = FLASH_SIZE
  RAM   : ORIGIN = RAM_ORIGIN,   LENGTH = RAM_SIZE
}

ASSERT(_stack_start - _stack_end >= MIN_STACK, "memory.x: less than MIN_STACK bytes of RAM left for the stack");
